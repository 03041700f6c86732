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
