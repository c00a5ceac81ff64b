"""Build of prtkit's one compiled file, the per-ray loops around Embree (src/prtkit/geometry/embree_rays.c).

Everything else is in pyproject.toml.  The library is optional: without a C compiler the install goes on,
and prtkit casts its rays through embreex instead, with the same bytes (prtkit.geometry.embree_loops).
No -ffast-math and no -march: -ffp-contract=off keeps every multiply and add separately rounded, so the
loops give the numpy formulas' bits on every x86-64 and ARM CPU.
"""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            "prtkit.geometry._embree_rays",
            ["src/prtkit/geometry/embree_rays.c"],
            extra_compile_args=["-O2", "-ffp-contract=off", "-fno-fast-math"],
            # A CFLAGS with -ffast-math also reaches the link line, where GCC adds crtfastmath.o: flush-to-zero
            # set for the whole process when the library loads (numpy's subnormals then change).  Undo it.
            extra_link_args=["-fno-fast-math"],
            optional=True,
        )
    ]
)
