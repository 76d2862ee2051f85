"""The stubs (fmpc/__init__.pyi, experiment.pyi) name exactly what the package exposes: classes,
their public members, functions; and every public member has a docstring."""

import ast
import inspect
import pathlib

import fmpc
import fmpc.experiment

PACKAGE = pathlib.Path(fmpc.__file__).parent


def stub_names(path):
    tree = ast.parse(path.read_text())
    top, members = set(), {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            top.add(node.name)
            members[node.name] = {n.name for n in node.body if isinstance(n, ast.FunctionDef) and not n.name.startswith("_")}
        elif isinstance(node, ast.FunctionDef):
            top.add(node.name)
    return top, members


def public(obj):
    return {n for n in dir(obj) if not n.startswith("_")}


def test_package_stub():
    top, members = stub_names(PACKAGE / "__init__.pyi")
    exposed = set(fmpc.__all__) - {"experiment"}
    assert top == exposed
    for cls, names in members.items():
        c = getattr(fmpc, cls)
        if issubclass(c, BaseException):
            continue
        assert names == public(c), cls
        for n in names:
            assert inspect.getdoc(getattr(c, n)), f"{cls}.{n} has no docstring"
    for f in top - set(members):
        assert inspect.getdoc(getattr(fmpc, f)), f


def test_experiment_stub():
    top, _ = stub_names(PACKAGE / "experiment.pyi")
    assert top == {n for n in public(fmpc.experiment) if inspect.isfunction(getattr(fmpc.experiment, n))}
    for n in top:
        assert inspect.getdoc(getattr(fmpc.experiment, n))
