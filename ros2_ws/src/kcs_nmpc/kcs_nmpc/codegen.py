"""C code generation of CasADi functions, compiled once by gcc and cached on disk.

The generated C text decides the cache key (sha256 of the text, the compiler's version and
its flags), so a changed model or horizon compiles anew and an unchanged one loads the cached
shared object. Flags are plain ``-O1`` (no ``-ffast-math``, no ``-march=native``): IEEE
arithmetic as the CasADi virtual machine does it, and the same numbers whether the cache
existed or not. There is no silent fallback: without a compiler ``compiled_function`` raises,
and ``compiled=False`` (the virtual machine, about 10x slower) is a choice the caller makes.

Cache folder: ``$KCS_NMPC_CACHE_DIR``, else ``$KCS_ROOT/.cache/kcs_nmpc`` (``env.sh`` sets
KCS_ROOT), else ``~/.cache/kcs_nmpc``.
"""

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Optional

import casadi as ca

#: -O1: as fast as -O2 on this straight-line code (0.25 against 0.45 ms measured, loaded
#: machine) and compiles in 60 % of the time
CFLAGS = ("-O1", "-fPIC", "-shared")


def cache_dir() -> Path:
    """The folder holding the compiled shared objects (see the module doc)."""
    explicit = os.environ.get("KCS_NMPC_CACHE_DIR")
    if explicit:
        return Path(explicit)
    root = os.environ.get("KCS_ROOT")
    if root:
        return Path(root) / ".cache" / "kcs_nmpc"
    return Path.home() / ".cache" / "kcs_nmpc"


def _compiler() -> str:
    cc = shutil.which(os.environ.get("CC", "gcc"))
    if cc is None:
        raise RuntimeError("kcs_nmpc: no C compiler found (gcc, or $CC) to compile the NMPC's "
                           "CasADi functions; install gcc or use NMPCConfig(compiled=False)")
    return cc


def _compiler_version(cc: str) -> str:
    out = subprocess.run([cc, "--version"], capture_output=True, text=True, check=True)
    return out.stdout.splitlines()[0] if out.stdout else cc


def generate_c(fn: ca.Function) -> str:
    """The C source of ``fn`` (CasADi's code generator, no main, no header)."""
    with tempfile.TemporaryDirectory() as tmp:
        name = f"{fn.name()}.c"
        cg = ca.CodeGenerator(name, {"with_header": False, "casadi_real": "double"})
        cg.add(fn)
        cg.generate(tmp + os.sep)
        return (Path(tmp) / name).read_text()


def compiled_function(fn: ca.Function, directory: Optional[Path] = None) -> ca.Function:
    """``fn`` as a compiled shared object (built now, or loaded from the cache).

    The object is written to a temporary name and moved into place, so processes compiling
    the same function at once do not see each other's half-written files.
    """
    source = generate_c(fn)
    cc = _compiler()
    key = hashlib.sha256("\n".join((source, _compiler_version(cc), " ".join(CFLAGS)))
                         .encode()).hexdigest()[:20]
    folder = cache_dir() if directory is None else Path(directory)
    so_path = folder / f"{fn.name()}_{key}.so"
    if not so_path.is_file():
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=folder) as tmp:
            c_path = Path(tmp) / f"{fn.name()}.c"
            c_path.write_text(source)
            tmp_so = Path(tmp) / so_path.name
            proc = subprocess.run([cc, *CFLAGS, str(c_path), "-o", str(tmp_so), "-lm"],
                                  capture_output=True, text=True)
            if proc.returncode != 0:
                raise RuntimeError(f"kcs_nmpc: compiling {fn.name()} failed:\n{proc.stderr}")
            os.replace(tmp_so, so_path)
    return ca.external(fn.name(), str(so_path))
