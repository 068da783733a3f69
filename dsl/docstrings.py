"""The docstrings of model fields (the string literal after a field), read when asked.

pydantic's ``use_attribute_docstrings`` reads them as each model is defined, by
tokenizing every class's source: 0.15 s of every command's start-up (measured by
``python -m cProfile -m rodplan solve ...``), for descriptions that only the JSON
Schema (``dsl.schema``) shows.  Here each module's source is parsed once, the first
time a description is asked for.
"""

from __future__ import annotations

import ast
import functools
import inspect
import sys


@functools.cache
def _module_docstrings(module: str) -> dict[str, dict[str, str]]:
    """Per class of ``module`` (by qualified name), its fields' docstrings."""
    tree = ast.parse(inspect.getsource(sys.modules[module]))
    out: dict[str, dict[str, str]] = {}

    def visit(body: list[ast.stmt], prefix: str) -> None:
        for node in body:
            if isinstance(node, ast.ClassDef):
                name = f"{prefix}{node.name}"
                out[name] = {
                    first.target.id: inspect.cleandoc(second.value.value)
                    for first, second in zip(node.body, node.body[1:], strict=False)
                    if isinstance(first, ast.AnnAssign) and isinstance(first.target, ast.Name)
                    and isinstance(second, ast.Expr) and isinstance(second.value, ast.Constant)
                    and isinstance(second.value.value, str)}
                visit(node.body, f"{name}.")

    visit(tree.body, "")
    return out


def field_docstrings(model: type) -> dict[str, str]:
    """The docstring of each field of ``model`` that has one, its bases' included (a field
    a class declares again takes that class's docstring, or keeps its base's)."""
    out: dict[str, str] = {}
    for cls in reversed(model.__mro__):
        if cls.__module__.startswith("rodplan."):
            out.update(_module_docstrings(cls.__module__).get(cls.__qualname__, {}))
    return out


def field_docstring(model: type, name: str) -> str | None:
    """The docstring of field ``name`` of ``model``, or ``None``."""
    return field_docstrings(model).get(name)
