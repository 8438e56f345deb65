"""Griffe extension of the documentation site: the members a class gets at import time.

A robot's functions (``Robot.mass_matrix``, ``FloatingBaseRobot.rnea``, ...) are attributes
generated from one table (:data:`symctl.symbolic.function_table.FUNCTIONS`, installed by
:func:`symctl.robots.model.install_functions`); reading the source, griffe sees none of them. For
each class of ``symctl`` it loads, this extension imports the class and adds every generated
member (a cached property whose getter carries its ``function_spec``) with the spec's docstring.
"""

from __future__ import annotations

import importlib

try:
    from griffe import Attribute, Docstring, Extension
except ImportError:  # without the docs extra (tests import generated_members only)
    Attribute = Docstring = None
    Extension = object


def generated_members(cls_object) -> dict[str, str]:
    """{name: docstring} of the members of ``cls_object`` generated from a function spec."""
    out = {}
    for name, value in vars(cls_object).items():
        spec = getattr(getattr(value, "func", None), "function_spec", None)
        if spec is not None:
            out[name] = spec.doc
    return out


class GeneratedMembers(Extension):
    """Add the generated members of every symctl class griffe loads."""

    def on_class_members(self, *, node, cls, agent, **kwargs) -> None:
        if not cls.path.startswith("symctl."):
            return
        try:
            obj = getattr(importlib.import_module(cls.module.path), cls.name)
        except (ImportError, AttributeError):
            return
        for name, doc in generated_members(obj).items():
            if name in cls.members:
                continue
            attr = Attribute(name, lineno=cls.lineno, endlineno=cls.lineno)
            attr.docstring = Docstring(doc, parent=attr)
            attr.labels |= {"property", "cached"}
            cls.set_member(name, attr)
