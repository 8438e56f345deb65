"""C code generation and compiled loading of robot functions."""

from .export import EXPORTED, compile_c, export_robot, load_compiled

__all__ = ["EXPORTED", "export_robot", "compile_c", "load_compiled"]
