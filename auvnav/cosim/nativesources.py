"""The sources of the native FMUs: where a model's C port and the shared C live, the names the
build writes itself, and the headers a port may hold beside its component."""

from __future__ import annotations

from pathlib import Path

from .nativedesc import UNITY_SOURCE, NativeBuildError
from .paths import FMUS_DIR

#: sub-folder of a build folder that holds the native FMUs (FMI 3 in NATIVE_SUBDIR/fmi3)
NATIVE_SUBDIR = "native"
SHARED_DIR_NAME = "_native"
COMPONENT_DIR_NAME = "native"
GUID_HEADER = "guid.h"
VARS_HEADER = "model_vars.h"
ZIGGURAT_HEADER = "ziggurat_tables.h"
#: the flags the FMUs are built with (and the readmes tell a user to rebuild with)
CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall", "-Wextra")
BUILD_INFO = ".auvnav-native.json"
_FMI2_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
_FMI3_HEADERS = ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")
#: the sources the build writes itself (a component's header may not take one of these names)
_GENERATED = (GUID_HEADER, VARS_HEADER, ZIGGURAT_HEADER, UNITY_SOURCE, "buildDescription.xml",
              *_FMI2_HEADERS, *_FMI3_HEADERS)
#: the C library's headers (C99, C11, and glibc's features.h, which its every header includes): a
#: file of sources/ by such a name would be included instead of it (the build passes -I.)
_LIBC_HEADERS = frozenset(f"{n}.h" for n in (
    "assert complex ctype errno fenv float inttypes iso646 limits locale math setjmp signal stdarg stdbool "
    "stddef stdint stdio stdlib string tgmath time wchar wctype stdalign stdatomic stdnoreturn threads uchar "
    "features").split())


def component_headers(model: str, fmus_dir: Path | str | None = None) -> list[Path]:
    """The headers of a model's C port (``fmus/<Model>/native/*.h``, included by its component
    and staged beside it into sources/), sorted. Raises NativeBuildError naming one that would
    shadow a shared, generated or C library header."""
    fmus_dir = Path(fmus_dir) if fmus_dir is not None else FMUS_DIR
    shared = {p.name for p in (fmus_dir / SHARED_DIR_NAME).glob("*.[ch]")}
    out = sorted((fmus_dir / model / COMPONENT_DIR_NAME).glob("*.h"))
    for h in out:
        what = ("C library header, which the C library's own headers would include instead"
                if h.name in _LIBC_HEADERS else "shared or generated source" if h.name in shared
                or h.name in _GENERATED else None)
        if what:
            raise NativeBuildError(f"{model}: fmus/{model}/{COMPONENT_DIR_NAME}/{h.name} has the name of a {what}; "
                                   f"rename it")
    return out
