"""Batch evaluation and C code generation of CasADi functions.

:func:`batch` maps a function over many samples (``Function.map``); :func:`compile_function`
generates C, compiles it with the system compiler at first use into a user cache folder
(``$XDG_CACHE_HOME/exo-pin`` or ``~/.cache/exo-pin``, keyed by a hash of the source, compiler,
flags and CasADi version) and loads it with ``casadi.external``; when no compiler is found or
compilation fails it falls back to the uncompiled function with a
:class:`CompilationFallbackWarning`.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import casadi as ca
import numpy as np

from ..errors import ParameterError

__all__ = [
    "CompilationFallbackWarning",
    "CompiledFunction",
    "batch",
    "bind_buffer",
    "compile_function",
    "compiled",
    "default_cache_dir",
]


class CompilationFallbackWarning(UserWarning):
    """C compilation of a CasADi function failed; the uncompiled function is used instead."""


def batch(
    fun: ca.Function,
    n: int,
    parallelization: Literal["serial", "thread"] = "serial",
    max_threads: int = 2,
) -> ca.Function:
    """Evaluate ``fun`` on n samples at once (``Function.map``).

    Every input and output gets n times its columns: sample k of q is column k of a (nq × n)
    matrix; a matrix output such as M (nv × nv) becomes (nv × n·nv), samples side by side.

    Args:
        fun: any function of this module (or any CasADi function).
        n: number of samples (≥ 1).
        parallelization: ``"serial"`` (one loop) or ``"thread"`` (``max_threads`` threads).
        max_threads: threads used by ``"thread"``.

    Returns:
        The mapped function.
    """
    if n < 1:
        raise ParameterError(f"n must be at least 1, however it is {n}")
    if parallelization == "thread":
        return fun.map(n, "thread", max_threads)
    if parallelization != "serial":
        raise ParameterError(
            f"parallelization must be 'serial' or 'thread', however it is {parallelization!r}"
        )
    return fun.map(n, "serial")


@dataclass(frozen=True)
class CompiledFunction:
    """The outcome of :func:`compile_function`.

    Attributes:
        function: the compiled function (``casadi.external``), or the input function if
            compilation was not possible.
        compiled: whether ``function`` runs compiled C code.
        from_cache: whether the shared library was already in the cache.
        library: the shared library's path, or ``None``.
        reason: why compilation was not possible (empty when compiled).
    """

    function: ca.Function
    compiled: bool
    from_cache: bool = False
    library: Path | None = None
    reason: str = ""


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/exo-pin``, or ``~/.cache/exo-pin`` when that variable is unset."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "exo-pin"


_FLAGS: tuple[str, ...] = ("-O3", "-shared", "-fPIC")


def compile_function(
    fun: ca.Function,
    *,
    cache_dir: Path | str | None = None,
    compiler: str = "gcc",
    timeout_s: float = 600.0,
) -> CompiledFunction:
    """Generate C for ``fun``, compile it once, and load it with ``casadi.external``.

    The library is ``<cache_dir>/<name>_<hash>.so``, the hash covering the generated source,
    the compiler and its flags (``-O3 -shared -fPIC``), so a changed model recompiles and an
    unchanged one loads from the cache. If no compiler is found (``shutil.which``), compilation
    fails or the library cannot be loaded, a :class:`CompilationFallbackWarning` is issued and
    ``fun`` itself is returned with ``compiled=False`` and the reason.

    Args:
        fun: the function to compile (e.g. ``batch(sym.rnea, 1000)``).
        cache_dir: where libraries are kept (default :func:`default_cache_dir`).
        compiler: the C compiler's name or path.
        timeout_s: longest compilation allowed [s].

    Returns:
        The :class:`CompiledFunction`.
    """
    name = fun.name()
    exe = shutil.which(compiler)
    if exe is None:
        return _fallback(fun, f"no C compiler {compiler!r} found on PATH")
    try:
        gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        gen.add(fun)
        source = gen.dump()
    except RuntimeError as exc:  # e.g. a function that cannot be code-generated
        return _fallback(fun, f"CasADi could not generate C for {name!r}: {exc}")
    key = hashlib.sha256(
        "\0".join([source, exe, *_FLAGS, str(getattr(ca, "__version__", "?"))]).encode()
    ).hexdigest()[:20]
    folder = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    library = folder / f"{name}_{key}.so"
    from_cache = library.is_file()
    if not from_cache:
        try:
            folder.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(dir=folder, prefix=".build-") as tmp:
                src = Path(tmp) / f"{name}.c"
                src.write_text(source)
                out = Path(tmp) / library.name
                run = subprocess.run(
                    [exe, *_FLAGS, "-o", str(out), str(src), "-lm"],
                    capture_output=True,
                    text=True,
                    timeout=timeout_s,
                    check=False,
                )
                if run.returncode != 0:
                    tail = (run.stderr or run.stdout).strip()[-2000:]
                    return _fallback(
                        fun, f"{compiler} failed with exit status {run.returncode}: {tail}"
                    )
                os.replace(out, library)  # atomic: a concurrent process sees all or nothing
        except (OSError, subprocess.SubprocessError) as exc:
            return _fallback(fun, f"could not compile into {folder}: {exc}")
    try:
        loaded = ca.external(name, str(library))
    except RuntimeError as exc:
        return _fallback(fun, f"could not load {library}: {exc}")
    return CompiledFunction(loaded, compiled=True, from_cache=from_cache, library=library)


def compiled(fun: ca.Function, *, cache_dir: Path | str | None = None) -> ca.Function:
    """``fun`` compiled to C (cached), or ``fun`` itself with a warning if that fails.

    Shorthand for ``compile_function(fun, cache_dir=cache_dir).function``.
    """
    return compile_function(fun, cache_dir=cache_dir).function


def bind_buffer(
    buffer: ca.FunctionBuffer, i: int, array: np.ndarray, *, result: bool = False
) -> None:
    """Bind a C-contiguous float64 array (its values in the order of input or output ``i``'s
    nonzeros) to ``i`` of a :meth:`casadi.Function.buffer`, read or written in place.

    The one place that works around CasADi 3.8.2's Python binding: its documented
    ``set_arg(i, buffer, size)`` is refused for a memoryview ("Wrong number or type of
    arguments"), the two-argument form works (``tests/test_codegen.py`` says when that changes).
    """
    if array.dtype != np.float64 or not array.flags.c_contiguous:
        raise ParameterError("a CasADi buffer needs a C-contiguous float64 array")
    view = memoryview(array.reshape(-1))  # type: ignore[arg-type]
    if result:
        buffer.set_res(i, view)  # type: ignore[call-arg]
    else:
        buffer.set_arg(i, view)  # type: ignore[call-arg]


def _fallback(fun: ca.Function, reason: str) -> CompiledFunction:
    warnings.warn(
        f"using the uncompiled CasADi function {fun.name()!r}: {reason}",
        CompilationFallbackWarning,
        stacklevel=3,
    )
    return CompiledFunction(fun, compiled=False, reason=reason)
