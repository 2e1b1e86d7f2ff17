"""The type stubs of the native module match the module (a stub drifting from the bindings
would mislead every type checker and IDE)."""

import ast
import inspect
import pathlib

import activevertex
from activevertex import _core

STUB = pathlib.Path(activevertex.__file__).with_name("_core.pyi")


def _stub_classes():
    tree = ast.parse(STUB.read_text())
    out = {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            out[node.name] = {n.name: n for n in node.body if isinstance(n, ast.FunctionDef)}
    return out


def _params(fn: ast.FunctionDef) -> list[str]:
    a = fn.args
    return [x.arg for x in a.posonlyargs + a.args + a.kwonlyargs if x.arg != "self"]


def test_every_stubbed_name_exists_and_every_public_name_is_stubbed():
    stub = _stub_classes()
    runtime = {n for n in dir(_core) if inspect.isclass(getattr(_core, n))}
    assert set(stub) == runtime
    for cls, methods in stub.items():
        obj = getattr(_core, cls)
        if issubclass(obj, Exception):
            continue
        public = {m for m in vars(obj) if not m.startswith("_") or m == "__getnewargs__"}
        assert set(methods) - {"__init__"} == public, cls


def test_stub_parameters_match_the_text_signatures():
    for cls, methods in _stub_classes().items():
        obj = getattr(_core, cls)
        for name, fn in methods.items():
            target = obj if name == "__init__" else getattr(obj, name)
            sig = getattr(target, "__text_signature__", None)
            if sig is None or isinstance(inspect.getattr_static(obj, name, None), property):
                continue
            sig = sig.replace("$self, ", "").replace("$self", "").replace("$type, ", "").replace("$cls, ", "")
            names = [p.split("=")[0].strip() for p in sig.strip("()").split(",") if p.strip() not in ("", "*", "/")]
            assert names == _params(fn), f"{cls}.{name}: runtime {names}, stub {_params(fn)}"
