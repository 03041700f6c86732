"""The layout keeps one copy of each rule: the HIL takes the protocol's
constants (value names, scalings, rates) from the headers generated from the
DBC, never typed again; the sources stay small."""
import re
import subprocess

import cantools
import pytest

from conftest import ROOT

DBC = cantools.database.load_file(str(ROOT / "firmware" / "proto" / "tandem.dbc"))
HIL_SOURCES = sorted((ROOT / "hil").rglob("*.[ch]pp"))
NUMBER = r"(?<![\w.])(\d+\.\d*(?:e-?\d+)?|\d+e-?\d+)(?![\w.])"
SCALED = r"[*/]\s*" + NUMBER + r"|" + NUMBER + r"\s*[*/]"


def strip_comments(text):
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    return re.sub(r"//[^\n]*", "", text)


def test_the_hil_types_no_dbc_value_name_scaling_or_state_number():
    names = {str(n) for m in DBC.messages for s in m.signals for n in (s.choices or {}).values()}
    scales = {s.scale for m in DBC.messages for s in m.signals if s.scale != 1}
    bad = []
    for f in HIL_SOURCES:
        code = strip_comments(f.read_text())
        for lit in re.findall(r'"([A-Z_0-9]+)"', code):
            if lit in names:
                bad.append(f"{f.name}: the value name \"{lit}\" (use the generated name tables)")
        # a scaling multiplies or divides a raw value
        for pair in re.findall(SCALED, code):
            lit = next(x for x in pair if x)
            if float(lit) in scales:
                bad.append(f"{f.name}: the DBC scaling {lit} (use TANDEM_PROTO_*_SCALE)")
        for m in re.findall(r"\b(mode|fault|state|status|opcode)_?\s*(?:==|!=)\s*\d+\b", code):
            bad.append(f"{f.name}: a {m} compared with a number (use the generated *_CHOICE)")
        for m in re.findall(r"\b0x[0-9a-fA-F]{3}\b", code):
            bad.append(f"{f.name}: the frame id {m} (use TANDEM_PROTO_*_FRAME_ID)")
    assert not bad, "\n".join(bad)


def test_the_check_above_finds_what_it_looks_for(tmp_path):
    """The grep is not vacuous: it flags each kind of copy in a sample."""
    sample = 'if (hb.state == 7) {} double a = x * 0.004; puts("HOLD"); id = 0x200;'
    code = strip_comments(sample)
    assert re.findall(r'"([A-Z_0-9]+)"', code) == ["HOLD"]
    assert 0.004 in {float(x) for pair in re.findall(SCALED, code) for x in pair if x}
    assert not re.findall(SCALED, "std::max(d, 1e-3)")  # a length, not a scaling
    assert re.findall(r"\b(mode|fault|state|status|opcode)_?\s*(?:==|!=)\s*\d+\b", code) == ["state"]
    assert re.findall(r"\b0x[0-9a-fA-F]{3}\b", code) == ["0x200"]


def test_no_source_file_is_over_400_lines_apart_from_generated_ones():
    files = subprocess.run(["git", "ls-files", "*.c", "*.h", "*.cpp", "*.hpp", "*.py", "tandem"], cwd=ROOT,
                           capture_output=True, text=True, check=True).stdout.split()
    big = [f"{f} ({n})" for f in files if (n := len((ROOT / f).read_text().splitlines())) > 400]
    assert not big, big


def test_comments_and_docs_point_only_inside_the_repository():
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()
    bad = []
    for f in files:
        p = ROOT / f
        if p.suffix in (".png", ".lcm") or not p.is_file():
            continue
        text = p.read_text(errors="replace")
        for pat in (r"\.\./shared", r"design section \d", r"ARCHITECTURE\.md", r"STYLE\.md", r"\b[Ii]ssue \d+"):
            if re.search(pat, text) and f != "tests/py/test_layout.py":
                bad.append(f"{f}: {pat}")
    assert not bad, bad


def test_tandem_help_names_the_scripts_commands_and_every_verb_of_the_tools():
    script = (ROOT / "tandem").read_text()
    dispatch = script[script.index('case "${1:-help}" in'):]
    own = {c for group in re.findall(r"^  ([a-z|-]+)\)", dispatch, re.M) for c in group.split("|")} - {"-h", "--help"}
    shown = subprocess.run([str(ROOT / "tandem"), "help"], capture_output=True, text=True, timeout=60).stdout
    # the rest goes to the tools (vcan too, but without a build first: it is often run under sudo)
    assert own == {"test", "build", "setup", "help", "vcan"}, own
    missing = sorted(c for c in own - {"vcan"} if not re.search(rf"\./tandem {re.escape(c)}\b", shown))
    from tandem_tools import commands
    verbs = {m.__name__.rsplit(".", 1)[1].replace("_", "-") for m in commands.modules()}
    missing += sorted(v for v in verbs if not re.search(rf"^    {re.escape(v)}\b", shown, re.M))
    assert len(verbs) >= 15 and not missing, missing
