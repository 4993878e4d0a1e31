"""Build of naogait's optional compiled kernels (everything else is in pyproject.toml).

``naogait._kernels`` transcribes the hottest float code of the engine and the simulator to C,
bit for bit (``src/naogait/_kernels.c`` and the parts it includes, ``src/naogait/_kernels_c/``).
It is optional: without a C compiler or Python's headers the build goes on without it and
naogait runs its pure-Python functions, which stay the reference.
"""

from glob import glob

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            "naogait._kernels",
            sources=["src/naogait/_kernels.c"],
            # the parts it includes, by domain (one translation unit)
            depends=sorted(glob("src/naogait/_kernels_c/*")),
            # No fused multiply-add and no merged sin/cos: the same operations as Python's
            # floats, so the results are the pure-Python functions' bit for bit.
            extra_compile_args=["-O2", "-ffp-contract=off", "-fno-builtin", "-std=c99"],
            libraries=["m"],
            optional=True,
        )
    ]
)
