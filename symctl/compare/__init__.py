"""Check hand-derived (published) closed-form models against the URDF-derived ones."""

from .run import CompareReport, CompareRow, available_specs, compare_model, load_spec

__all__ = ["compare_model", "load_spec", "available_specs", "CompareReport", "CompareRow"]
