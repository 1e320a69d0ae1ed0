"""The pure cores' public functions say what they take and give, with units
(docs/CONVENTIONS.md, "Types and units").

As python-control checks its own (control/tests/docstrings_test.py): every public function and
method of the modules below has a numpy-style docstring whose ``Parameters`` section names each
parameter, and a ``Returns`` section when it returns something.
"""

from __future__ import annotations

import importlib
import inspect
import re
from collections.abc import Callable, Iterator

import pytest

CORES = ("obc.pursuit", "obc.formation", "link.channel", "obc.autopilot", "sim.sixdof")


def _plain(obj: object) -> Callable[..., object] | None:
    """The Python function behind a public callable (numba's dispatchers keep it)."""
    fn = getattr(obj, "py_func", obj)
    return fn if inspect.isfunction(fn) else None


def _public(module_name: str) -> Iterator[tuple[str, Callable[..., object]]]:
    mod = importlib.import_module(module_name)
    for name, obj in vars(mod).items():
        if name.startswith("_"):
            continue
        fn = _plain(obj)
        if fn is not None and fn.__module__ == module_name:
            yield f"{module_name}.{name}", fn
        elif inspect.isclass(obj) and obj.__module__ == module_name:
            for attr, member in vars(obj).items():
                f = _plain(member)
                if f is not None and not attr.startswith("_"):
                    yield f"{module_name}.{name}.{attr}", f


def _section(doc: str, title: str) -> str | None:
    m = re.search(rf"^{title}\n-+\n(.*?)(?=^\w[\w ]*\n-+\n|\Z)", doc, re.M | re.S)
    return None if m is None else m.group(1)


ALL = [item for m in CORES for item in _public(m)]


def test_the_cores_have_public_functions() -> None:
    assert len(ALL) > 40  # the check below is not vacuous


@pytest.mark.parametrize(("name", "fn"), ALL, ids=[n for n, _ in ALL])
def test_public_function_documents_parameters_and_returns(name: str,
                                                          fn: Callable[..., object]) -> None:
    doc = inspect.getdoc(fn)
    assert doc, f"{name}: no docstring"
    sig = inspect.signature(fn)
    params = [p for p in sig.parameters if p not in ("self", "cls")]
    if params:
        section = _section(doc, "Parameters")
        assert section is not None, f"{name}: no Parameters section"
        listed = {w.strip() for line in section.splitlines()
                  if line and not line[0].isspace() for w in line.split(":")[0].split(",")}
        missing = [p for p in params if p not in listed]
        assert not missing, f"{name}: parameters not documented: {missing}"
    returns = sig.return_annotation
    if returns is inspect.Signature.empty:  # unannotated (numba kernels): read the code
        gives = re.search(r"^\s+return \S", inspect.getsource(fn), re.M) is not None
    else:
        gives = returns not in ("None", None)
    if gives:
        assert _section(doc, "Returns") is not None, f"{name}: no Returns section"
