"""The type stubs (`_native.pyi`) and the extension module agree, and docstrings are there."""

import ast
import inspect
from pathlib import Path

import thermal_vpr as tv
from thermal_vpr import _native

STUB = Path(tv.__file__).with_name("_native.pyi")


def stub_names():
    tree = ast.parse(STUB.read_text())
    classes, functions = {}, set()
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            classes[node.name] = {n.name for n in node.body if isinstance(n, ast.FunctionDef)}
        elif isinstance(node, ast.FunctionDef):
            functions.add(node.name)
    return classes, functions


def runtime_names():
    classes, functions = {}, set()
    for name, value in vars(_native).items():
        if name.startswith("_"):
            continue
        if inspect.isclass(value):
            classes[name] = {m for m in vars(value) if not m.startswith("_") or m in (
                "__init__", "__len__", "__getitem__", "__contains__")}
        elif callable(value):
            functions.add(name)
    return classes, functions


def test_stubs_match_the_module():
    stub_classes, stub_functions = stub_names()
    rt_classes, rt_functions = runtime_names()
    assert set(stub_classes) == set(rt_classes)
    assert stub_functions == rt_functions
    for name, methods in rt_classes.items():
        stubbed = stub_classes[name] - {"__init__"}
        assert stubbed == methods - {"__init__"}, name


def test_the_extension_uses_the_stable_abi():
    # One abi3 wheel for CPython >= 3.9: the module's file is tagged .abi3.
    assert Path(_native.__file__).name.startswith("_native.abi3.")


def test_py_typed_is_shipped():
    assert Path(tv.__file__).with_name("py.typed").exists()


def test_docstrings_come_from_the_rust_docs():
    for obj in [tv.Vocabulary, tv.Vocabulary.train, tv.Database.query, tv.Orb, tv.Pipeline,
                tv.LoopDetector.insert_and_detect, tv.preprocess, tv.eval.Study,
                tv.eval.recall_at_n, tv.synth.generate]:
        assert obj.__doc__ and len(obj.__doc__) > 40, obj
    assert "DBoW2" in tv.Vocabulary.train.__doc__
