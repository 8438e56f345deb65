"""Check hand-derived (published) closed-form models against the URDF-derived ones."""

from .closed_form import ClosedFormModel, closed_form_model
from .run import CompareReport, CompareRow, available_specs, compare_model, load_spec

__all__ = ["compare_model", "load_spec", "available_specs", "CompareReport", "CompareRow", "closed_form_model",
           "ClosedFormModel"]
