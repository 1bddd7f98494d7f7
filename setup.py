"""Build hook for the compiled per-step kernel (everything else is in pyproject.toml)."""
from setuptools import Extension, setup

# optional: without a C compiler the install goes on and the numpy reference path runs.
# -fno-wrapv undoes Python's -fwrapv, which keeps gcc from vectorising the banded solve's
# index arithmetic (1.9x slower on the slab track's band, benchmarks/README.md)
# fmus/contact/wheel_rail.c (the wheel-rail contact) is linked into the same library.
setup(ext_modules=[Extension("fmus.fem._kernels", ["fmus/fem/kernels.c", "fmus/contact/wheel_rail.c"],
                             extra_compile_args=["-O3", "-fno-wrapv", "-fno-math-errno"],
                             optional=True)])
