"""The committed stub sgp/_sgp.pyi against the built module: the same
names, the same parameters (names, kinds, defaults) and the same methods
and properties of Platform. Change the Rust side, then the stub."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import sgp
from sgp import _sgp

STUB = Path(sgp.__file__).with_name("_sgp.pyi")


def stub() -> ast.Module:
    return ast.parse(STUB.read_text())


def params(fn: ast.FunctionDef) -> list[tuple[str, str, object]]:
    """(name, kind, default) of a stub function's parameters."""
    a = fn.args
    out = []
    positional = a.posonlyargs + a.args
    defaults = [None] * (len(positional) - len(a.defaults)) + list(a.defaults)
    for p, d in zip(positional, defaults):
        out.append((p.arg, "POSITIONAL_OR_KEYWORD", ast.literal_eval(d) if d is not None else inspect.Parameter.empty))
    for p, d in zip(a.kwonlyargs, a.kw_defaults):
        out.append((p.arg, "KEYWORD_ONLY", ast.literal_eval(d) if d is not None else inspect.Parameter.empty))
    return [p for p in out if p[0] != "self"]


def native_params(fn: object) -> list[tuple[str, str, object]]:
    sig = inspect.signature(fn)
    return [(p.name, p.kind.name, p.default) for p in sig.parameters.values()]


def test_the_stub_names_every_function_and_constant_and_nothing_else() -> None:
    tree = stub()
    functions = {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}
    constants = {n.target.id for n in tree.body if isinstance(n, ast.AnnAssign)}
    classes = {n.name for n in tree.body if isinstance(n, ast.ClassDef)}
    public = {n for n in dir(_sgp) if not n.startswith("_")}
    native_functions = {n for n in public if callable(getattr(_sgp, n)) and not isinstance(getattr(_sgp, n), type)}
    native_classes = {n for n in public if isinstance(getattr(_sgp, n), type)}
    assert set(functions) == native_functions
    assert classes == native_classes
    assert constants == public - native_functions - native_classes


def test_every_function_has_the_stubs_parameters() -> None:
    for fn in (n for n in stub().body if isinstance(n, ast.FunctionDef)):
        got = native_params(getattr(_sgp, fn.name))
        assert got == params(fn), fn.name


def test_platform_has_the_stubs_methods_and_properties() -> None:
    cls = next(n for n in stub().body if isinstance(n, ast.ClassDef) and n.name == "Platform")
    methods = {n.name: n for n in cls.body if isinstance(n, ast.FunctionDef)}
    native = {n for n in vars(_sgp.Platform) if not n.startswith("__")}
    assert set(methods) == native
    for name, fn in methods.items():
        attr = inspect.getattr_static(_sgp.Platform, name)
        is_property = any(isinstance(d, ast.Name) and d.id == "property" for d in fn.decorator_list)
        if is_property:
            assert type(attr).__name__ == "getset_descriptor", name
        else:
            assert native_params(getattr(_sgp.Platform, name)) == [
                (n, k, d) for n, k, d in params(fn)], name
