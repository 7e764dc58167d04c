"""Code generation from a compiled Plan: the runtime as a dependency-free C99
library for a microcontroller (`animotion export --target c`).

It reads only the runtime's Plan and op registry, never the compiler or lark,
so a `.plan` exports on a machine that has no parser installed.
"""
