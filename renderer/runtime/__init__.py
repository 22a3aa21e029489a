"""How the kernels are compiled and run: jit decorators, first-run notice, memory."""
