"""The type stubs describe the extension as built: every public name of geta._native (and of each of
its classes) is in _native.pyi, and the stubs name nothing the extension lacks."""

import ast
import inspect
from pathlib import Path

import geta
from geta import _native

STUB = Path(geta.__file__).with_name("_native.pyi")


def stub_names():
    tree = ast.parse(STUB.read_text())
    top, members = set(), {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            top.add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            if not node.target.id.startswith("_"):
                top.add(node.target.id)
        if isinstance(node, ast.ClassDef):
            members[node.name] = {
                n.name for n in node.body if isinstance(n, ast.FunctionDef) and not n.name.startswith("_")
            }
    return top, members


def public(obj):
    return {n for n in dir(obj) if not n.startswith("_")}


def test_the_stubs_name_every_public_item_of_the_extension():
    top, members = stub_names()
    built = public(_native)
    assert built - top == set(), "in geta._native but missing from _native.pyi"
    assert top - built == set(), "in _native.pyi but not in geta._native"
    for name, stubbed in members.items():
        cls = getattr(_native, name)
        assert inspect.isclass(cls), name
        assert public(cls) - stubbed == set(), f"{name}: members missing from _native.pyi"
        assert stubbed - public(cls) == set(), f"{name}: stubbed members the class lacks"
