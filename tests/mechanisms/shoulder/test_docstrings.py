"""The public API of the shoulder package: numpydoc docstrings whose examples run, and complete type hints."""

import ast
import dataclasses
import doctest
import importlib
import inspect
import textwrap

import pytest

MODULES = ("geometry", "kinematics", "velocity", "gears", "statics", "analysis", "scene", "synthesis",
           "static_synthesis")  # fmt: skip


def _module(name):
    return importlib.import_module(f"rehabkit.mechanisms.shoulder.{name}")


def _public():
    """(qualified name, object) for every function and class in the modules' ``__all__``."""
    out = []
    for m in MODULES:
        mod = _module(m)
        for name in mod.__all__:
            obj = getattr(mod, name)
            obj = getattr(obj, "__wrapped__", obj)  # functools.cache
            if (inspect.isfunction(obj) or inspect.isclass(obj)) and obj.__module__ == mod.__name__:
                out.append((f"{m}.{name}", obj))
    return out


def _methods(cls):
    """The public methods of a class defined in its body (properties included), and the dunder protocols."""
    for name, value in vars(cls).items():
        if name.startswith("_") and name not in ("__iter__", "__len__", "__getitem__"):
            continue
        if isinstance(value, property):
            yield name, value.fget
        elif isinstance(value, (classmethod, staticmethod)):
            yield name, value.__func__
        elif inspect.isfunction(value):
            yield name, value


def _raises(func) -> bool:
    """Whether the function's own body (not a nested function) has a raise statement."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(func)))
    body = tree.body[0]
    stack = list(body.body)
    while stack:
        node = stack.pop()
        if isinstance(node, ast.Raise):
            return True
        if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)):
            stack.extend(ast.iter_child_nodes(node))
    return False


def _section(doc: str, name: str) -> bool:
    return f"{name}\n{'-' * len(name)}" in doc


PUBLIC = _public()


@pytest.mark.parametrize("name", MODULES)
def test_the_examples_run(name):
    result = doctest.testmod(_module(name), optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0


@pytest.mark.parametrize("qualname, obj", PUBLIC, ids=[q for q, _ in PUBLIC])
def test_numpydoc_sections(qualname, obj):
    doc = inspect.getdoc(obj) or ""
    if not getattr(obj, "_is_protocol", False):  # a typing.Protocol only describes: nothing to run
        assert _section(doc, "Examples"), f"{qualname}: no Examples"
    if inspect.isclass(obj):
        assert _section(doc, "Parameters") or _section(doc, "Attributes"), f"{qualname}: no Parameters/Attributes"
        post = vars(obj).get("__post_init__" if dataclasses.is_dataclass(obj) else "__init__")
        if post is not None and not getattr(obj, "_is_protocol", False) and _raises(post):
            assert _section(doc, "Raises"), f"{qualname}: raises in its constructor, no Raises"
        for name, method in _methods(obj):
            mdoc = inspect.getdoc(method) or ""
            if name.startswith("_"):
                continue
            assert mdoc, f"{qualname}.{name}: no docstring"
            if _raises(method):
                assert _section(mdoc, "Raises"), f"{qualname}.{name}: raises, no Raises"
        return
    signature = inspect.signature(obj)
    if signature.parameters:
        assert _section(doc, "Parameters"), f"{qualname}: no Parameters"
        for param in signature.parameters:
            assert param in doc, f"{qualname}: parameter {param} not described"
    if signature.return_annotation not in ("None", None):
        assert _section(doc, "Returns"), f"{qualname}: no Returns"
    if _raises(obj):
        assert _section(doc, "Raises"), f"{qualname}: raises, no Raises"


@pytest.mark.parametrize("qualname, obj", PUBLIC, ids=[q for q, _ in PUBLIC])
def test_public_signatures_are_annotated(qualname, obj):
    functions = [(qualname, obj)] if inspect.isfunction(obj) else [(f"{qualname}.{n}", f) for n, f in _methods(obj)]
    if inspect.isclass(obj) and "__init__" not in vars(obj):  # dataclasses: the fields are the signature
        for name, param in inspect.signature(obj).parameters.items():
            assert param.annotation is not inspect.Parameter.empty, f"{qualname}: field {name} has no type"
    for name, func in functions:
        signature = inspect.signature(func)
        for pname, param in signature.parameters.items():
            if pname in ("self", "cls"):
                continue
            assert param.annotation is not inspect.Parameter.empty, f"{name}: parameter {pname} has no type"
        assert signature.return_annotation is not inspect.Signature.empty, f"{name}: no return type"
