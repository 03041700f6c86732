"""The tools' one entry point (python -m tandem_tools VERB, ./tandem VERB):
every verb listed and loadable, every verb's --help exits 0, every bad option
exits 2 with one line, and the exit statuses are the C header's."""
import re
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

from conftest import ROOT
from tandem_tools import exits
from tandem_tools.__main__ import parser

TOOLS = [sys.executable, "-m", "tandem_tools"]


def verb_paths():
    """every parser of the tree, as the words that reach it: ['log', 'info'], ['flash'], ..."""
    out = []

    def walk(p, words):
        subs = [a for a in p._actions if a.__class__.__name__ == "_SubParsersAction"]
        if words and not subs:
            out.append(words)
        for a in subs:
            for name, child in a.choices.items():
                walk(child, words + [name])
    walk(parser(), [])
    return out


def run_all(cmds):
    with ThreadPoolExecutor(4) as ex:
        return list(ex.map(lambda c: subprocess.run(TOOLS + c, capture_output=True, text=True, timeout=120), cmds))


def test_every_verb_the_readme_shows_is_a_verb_of_the_tools_and_loads():
    shown = subprocess.run(TOOLS + ["--help"], capture_output=True, text=True, timeout=60)
    assert shown.returncode == 0, shown.stderr
    assert "cannot be loaded" not in shown.stdout, shown.stdout
    readme = (ROOT / "README.md").read_text()
    set_up = {"setup", "build", "test", "help"}  # the bash script's own (before the venv exists)
    verbs = set(re.findall(r"\./tandem ([a-z][a-z0-9-]+)", readme)) - set_up
    assert len(verbs) >= 10, verbs  # the grep found the README's commands
    listed = {w[0] for w in verb_paths()}
    assert verbs <= listed, verbs - listed


def test_every_verb_and_subcommand_answers_help_with_exit_0():
    paths = verb_paths()
    assert len(paths) >= 25, paths
    for words, p in zip(paths, run_all([w + ["--help"] for w in paths])):
        assert p.returncode == 0, (words, p.stderr)
        assert "usage" in p.stdout.lower(), (words, p.stdout)


def test_a_bad_option_exits_2_with_one_line_on_every_verb():
    paths = verb_paths()
    for words, p in zip(paths, run_all([w + ["--no-such-option"] for w in paths])):
        lines = [l for l in p.stderr.splitlines() if l.strip()]
        assert p.returncode == exits.BAD_INPUT, (words, p.returncode, p.stderr)
        assert len(lines) == 1, (words, p.stderr)  # (argparse names a missing argument before an unknown one)
        assert "Traceback" not in p.stderr and not p.stdout.strip(), (words, p.stdout)


def test_the_exit_statuses_mirror_the_c_header():
    header = (ROOT / "host" / "tandem_exit.h").read_text()
    c = {m.group(1): int(m.group(2)) for m in re.finditer(r"TANDEM_EXIT_(\w+) = (\d+)", header)}
    py = {k: v for k, v in vars(exits).items() if k.isupper() and isinstance(v, int)}
    assert len(c) == 5 and c == py, (c, py)


def test_no_tool_module_reaches_into_sys_path_and_no_test_runs_a_script():
    tools = [p for p in (ROOT / "tools").rglob("*.py")]
    assert tools and not [p for p in tools if "sys.path.insert" in p.read_text()]
    assert not list((ROOT / "tools").glob("*.py"))  # every tool is a module of the package
    tests = [p for p in (ROOT / "tests").rglob("*.py") if p.name != "test_cli.py"]
    assert not [p for p in tests if re.search(r"tools\" */ \"\w+\.py\"|tools/\w+\.py", p.read_text())]
