"""Parameter files in params.csv's format (name,unit,default,min,max,description;
'#' lines are comments): the schema itself and the files written for --params."""
import csv

from tandem_tools import paths

SCHEMA = paths.PARAMS_CSV


def rows(path=SCHEMA):
    """the file's rows in order, as dicts of its columns"""
    with open(path) as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


def defaults(path=SCHEMA):
    """{name: default value}"""
    return {r["name"]: float(r["default"]) for r in rows(path)}


def schema_hash(path=SCHEMA):
    """the firmware table's identity a controller answers UDS 22 F1A1 with: the generator's own function
    (firmware/params/gen_params.py), so that the two cannot differ"""
    import importlib.util
    spec = importlib.util.spec_from_file_location("gen_params", paths.ROOT / "firmware" / "params" / "gen_params.py")
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    return gen.schema_hash(gen.load(path))
