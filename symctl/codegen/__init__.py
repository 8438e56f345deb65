"""C code generation: robot functions (compiled and loaded back) and controllers as dependency-free C."""

from .controller import export_controller
from .export import EXPORTED, compile_c, export_robot, load_compiled

__all__ = ["EXPORTED", "export_robot", "compile_c", "load_compiled", "export_controller"]
