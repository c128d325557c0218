"""Build of the C VM extension `rmr.vm._cvm` (rmr/vm/c). Everything else is in
pyproject.toml. Without a working C compiler the build prints why and goes
on: rmr then runs the Python reference VM (`rmr run --engine py`)."""

import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

C_DIR = "rmr/vm/c"
SOURCES = [f"{C_DIR}/{name}.c" for name in ("_cvm", "program", "store", "match", "exec", "verify")]


class OptionalBuildExt(build_ext):
    """Build the C VM if possible; never fail the install because of it."""

    def run(self):
        try:
            super().run()
        except Exception as e:  # no compiler at all
            self._skip(e)

    def build_extension(self, ext):
        try:
            super().build_extension(ext)
        except Exception as e:  # the compiler failed
            self._skip(e)

    @staticmethod
    def _skip(e):
        print(f"warning: the C VM (rmr.vm._cvm) was not built: {e}\n"
              "warning: rmr will run the Python reference VM; install a C compiler "
              "(e.g. gcc) and reinstall to get the C engine", file=sys.stderr)


setup(
    ext_modules=[Extension("rmr.vm._cvm", SOURCES, include_dirs=[C_DIR],
                           extra_compile_args=["-std=c99", "-O2"])],
    cmdclass={"build_ext": OptionalBuildExt},
)
