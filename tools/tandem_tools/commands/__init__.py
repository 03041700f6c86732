"""The verbs: one module each, found by listing this folder. A module gives
add_parser(subparsers), whose parser sets `func` (called with the parsed
arguments, returning the exit status). A verb whose module cannot be imported
still appears, and says why when used; the others keep working."""
import importlib
import pkgutil


class _Broken:
    """a verb whose module failed to import"""

    def __init__(self, name, error):
        self.name, self.error = name, error

    def add_parser(self, sub):
        verb = self.name.replace("_", "-")
        why = f"{type(self.error).__name__}: {self.error}"
        p = sub.add_parser(verb, help=f"(cannot be loaded: {why})")

        def fail(_a):
            raise SystemExit(f"{verb}: cannot be loaded: {why}")
        p.set_defaults(func=fail, passthrough=True)


def modules():
    """every verb's module, in name order"""
    out = []
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda i: i.name):
        try:
            out.append(importlib.import_module(f"{__name__}.{info.name}"))
        except Exception as e:  # noqa: BLE001 - any failure to import is reported per verb
            out.append(_Broken(info.name, e))
    return out
