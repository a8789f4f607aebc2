"""The fused layered tick: `fused_tick.cpp`, compiled at first use and cached, called through ctypes.

The whole tick (every layer, the delayed edges, the drive, the activation, the readout) is one call, and so is its
backward through time over a whole sequence; the per-layer TorchScript ops of `decentral.brain.kernels` cost
~10 us each, ~1,300 per training mini-batch. The kernel reads the weights straight from a core's flat value
vector, so it needs no materialised blocks either. `decentral.brain.core.LayeredCore` uses it for CPU tensors of
float32 or float64 wherever it is available; the pure-PyTorch path stays the reference (tests/brain/test_fused_tick.py).

Build. The source needs no torch headers: ``g++`` (or ``$CXX``, or ``c++``) compiles it in about a second into
``$DECENTRAL_CACHE_DIR`` (default ``$XDG_CACHE_HOME/decentral``, i.e. ``~/.cache/decentral``), in a folder named
by a hash of the source, the compiler, the flags and this CPU's features, so that an edit, another compiler or
another machine sharing the home directory builds its own copy. Concurrent first uses (test workers) each build
into a temporary name and rename it into place, with the sha256 of the built file beside it
(``libdecentral_fused.so.sha256``): a cached library whose bytes no longer match it (truncated, corrupted) is
rebuilt, never loaded. Without a compiler, or if the build fails, the pure-PyTorch path
runs after a one-line warning. ``DECENTRAL_FUSED=0`` (or false/off/no) forces the pure-PyTorch path (and silences the
warning), 1/true/on/yes or unset uses the kernel; any other value is a one-line error.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import numpy as np
import torch

SOURCE = Path(__file__).with_name("fused_tick.cpp")
ENV_SWITCH = "DECENTRAL_FUSED"
_VERSION = 4  # must equal decentral_fused_version() of the source
# Tried in order: libmvec's vectorised tanh/exp (glibc >= 2.35), then the plain math library, then without
# -march=native (a compiler that does not know this CPU).
_FLAG_SETS = (
    ["-O3", "-march=native", "-fopenmp-simd", "-DDECENTRAL_MVEC", "-lmvec"],
    ["-O3", "-march=native", "-fopenmp-simd"],
    ["-O3", "-fopenmp-simd"],
)

_lib: ctypes.CDLL | None = None
_tried = False
_failure: str | None = None


class Plan(ctypes.Structure):
    """Mirror of `struct Plan` in fused_tick.cpp."""

    _fields_ = [(name, ctypes.c_int64) for name in ("n", "n_in", "n_out", "act")] + [
        (name, ctypes.c_void_p) for name in (
            "order", "rec_ptr", "rec_src", "rec_vid", "fwd_ptr", "fwd_src", "fwd_vid", "inp_ptr", "inp_k",
            "inp_vid", "bias_vid", "out_ptr", "out_o", "out_vid", "bout_vid", "orec_ptr", "orec_dst", "orec_vid",
            "ofwd_ptr", "ofwd_dst", "ofwd_vid")]


def requested() -> bool:
    """False when ``DECENTRAL_FUSED=0`` (or ``false``/``off``/``no``) forces the pure-PyTorch path; ``1``/``true``/
    ``on``/``yes`` or unset: the kernel. Any other value is a one-line `UserError` (`decentral.errors.switch`)."""
    from decentral.errors import switch

    return switch(ENV_SWITCH)


def cache_dir() -> Path:
    root = os.environ.get("DECENTRAL_CACHE_DIR")
    if root:
        return Path(root)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "decentral"


def _compiler() -> str | None:
    for name in (os.environ.get("CXX"), "g++", "c++", "clang++"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def _cpu_features() -> str:
    """What -march=native depends on: this CPU's feature flags (Linux), else the platform's description."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith(("flags", "Features")):
                return line
    except OSError:
        pass
    return platform.processor() + platform.machine()


DIGEST_SUFFIX = ".sha256"


def _file_digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _verified(target: Path) -> bool:
    """Whether the cached library is the one that was built: its sha256 matches the digest written beside it
    when it was built. A truncated or corrupted file (a full disk, a crash mid-copy, another process writing
    there) would otherwise be mapped by the dynamic loader and kill the process (SIGBUS), not raise."""
    digest = target.with_name(target.name + DIGEST_SUFFIX)
    try:
        return target.is_file() and digest.is_file() and digest.read_text().strip() == _file_digest(target)
    except OSError:
        return False


def _discard(target: Path) -> None:
    for path in (target, target.with_name(target.name + DIGEST_SUFFIX)):
        try:
            path.unlink()
        except OSError:
            pass


def _build(compiler: str) -> Path:
    """The cached shared library, compiled if missing (or if it fails its digest check: rebuilt); raises
    RuntimeError with the compiler's first error."""
    source, cpu = SOURCE.read_bytes(), _cpu_features().encode() + platform.machine().encode()
    targets = []
    for flags in _FLAG_SETS:
        digest = hashlib.sha256(b"\0".join([source, compiler.encode(), " ".join(flags).encode(), cpu])).hexdigest()
        targets.append((flags, cache_dir() / f"fused-{digest[:16]}" / "libdecentral_fused.so"))
    for _, target in targets:  # a build with any flag set, so that a set that fails here is not retried each time
        if _verified(target):
            return target
        if target.exists():  # damaged, or from before digests were kept: built again
            _discard(target)
    errors = []
    for flags, target in targets:
        folder = target.parent
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(suffix=".so", dir=folder)
        os.close(fd)
        libs = [f for f in flags if f.startswith("-l")]
        cmd = [compiler, *[f for f in flags if not f.startswith("-l")], "-shared", "-fPIC", "-std=c++17",
               str(SOURCE), "-o", tmp, *libs]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode == 0:
            # The digest first, then the library: a reader that finds the library finds its digest too (a
            # concurrent build of the same source writes the same bytes, so either digest fits either file).
            digest_tmp = Path(tmp).with_suffix(".sha256.tmp")
            digest_tmp.write_text(_file_digest(Path(tmp)) + "\n")
            os.replace(digest_tmp, target.with_name(target.name + DIGEST_SUFFIX))
            os.replace(tmp, target)
            return target
        os.unlink(tmp)
        lines = [ln for ln in done.stderr.splitlines() if "error" in ln] or done.stderr.splitlines() or ["?"]
        errors.append(lines[0].strip())
    raise RuntimeError(errors[-1])


def library() -> ctypes.CDLL | None:
    """The loaded kernel library, or None (switched off, no compiler, or the build failed: warned once)."""
    global _lib, _tried, _failure
    if _tried:
        return _lib
    _tried = True
    if not requested():
        return None
    compiler = _compiler()
    if compiler is None:
        _failure = "no C++ compiler found (g++, c++, clang++ or $CXX)"
    else:
        try:
            lib = ctypes.CDLL(str(_build(compiler)))
            if lib.decentral_fused_version() != _VERSION:
                raise RuntimeError("stale kernel library")
            _declare(lib)
            _lib = lib
        except (OSError, RuntimeError) as error:
            _failure = f"could not build decentral/brain/fused_tick.cpp ({error})"
    if _lib is None:
        # warn_explicit at a "file" with no source: Python prints the message as one line, without a code line
        warnings.warn_explicit(f"{_failure}; the BrainRNN tick runs on the slower pure-PyTorch path "
                               f"(set {ENV_SWITCH}=0 to choose it and silence this)", RuntimeWarning,
                               "decentral.brain.fused", 0)
    return _lib


def available() -> bool:
    return library() is not None


def failure() -> str | None:
    """Why the fused kernel is not in use after `library()` (None if it is, or if it was switched off)."""
    return _failure


def _reset_for_tests() -> None:
    """Forget the loaded library so that the next `library()` reads the environment again."""
    global _lib, _tried, _failure
    _lib, _tried, _failure = None, False, None


def _declare(lib: ctypes.CDLL) -> None:
    p, i64 = ctypes.c_void_p, ctypes.c_int64
    for suffix in ("f32", "f64"):
        fwd = getattr(lib, f"decentral_forward_{suffix}")
        fwd.argtypes = [p, p, p, p, p, i64, i64, p, p, p]
        fwd.restype = None
        bwd = getattr(lib, f"decentral_backward_{suffix}")
        bwd.argtypes = [p, p, p, p, p, p, i64, i64, i64, p, p, p, p]
        bwd.restype = None


# ------------------------------------------------------------------------------------------------------------
# The structure of one core, in the kernel's terms.
def plan_arrays(kind, a, b, delayed, layer_of, position, kinds, n_outputs: int) -> dict[str, np.ndarray]:
    """The kernel's index arrays (internal order) from a core's value layout (see `ValueLayout.arrays`).

    `kinds` = (edge, input, bias, readout, readout bias) codes of the layout. An edge reads the previous tick
    when it is delayed or its source layer is not before its destination's, as in `LayeredCore._split_edges`.
    """
    EDGE, INPUT, BIAS, OUT, OUTBIAS = kinds
    n = int(layer_of.shape[0])
    ids = np.arange(kind.shape[0], dtype=np.int64)

    def csr(rows, cols, vids):
        order = np.lexsort((cols, rows))
        ptr = np.zeros(n + 1, dtype=np.int64)
        np.add.at(ptr, rows + 1, 1)
        return np.cumsum(ptr), cols[order].astype(np.int64), vids[order].astype(np.int64)

    e = kind == EDGE
    src, dst = a[e], b[e]
    recurrent = delayed[e] | (layer_of[src] >= layer_of[dst])
    arrays = {"order": np.argsort(position).astype(np.int64)}
    for name, sel in (("rec", recurrent), ("fwd", ~recurrent)):
        arrays[f"{name}_ptr"], arrays[f"{name}_src"], arrays[f"{name}_vid"] = csr(
            position[dst[sel]], position[src[sel]], ids[e][sel])
        # the same edges by source, for the backward's pull form
        arrays[f"o{name}_ptr"], arrays[f"o{name}_dst"], arrays[f"o{name}_vid"] = csr(
            position[src[sel]], position[dst[sel]], ids[e][sel])
    sel = kind == INPUT
    arrays["inp_ptr"], arrays["inp_k"], arrays["inp_vid"] = csr(position[b[sel]], a[sel], ids[sel])
    bias_vid = np.full(n, -1, dtype=np.int64)
    sel = kind == BIAS
    bias_vid[position[a[sel]]] = ids[sel]
    arrays["bias_vid"] = bias_vid
    sel = kind == OUT
    arrays["out_ptr"], arrays["out_o"], arrays["out_vid"] = csr(position[a[sel]], b[sel], ids[sel])
    bout_vid = np.full(n_outputs, -1, dtype=np.int64)
    sel = kind == OUTBIAS
    bout_vid[a[sel]] = ids[sel]
    arrays["bout_vid"] = bout_vid
    return {k: np.ascontiguousarray(v) for k, v in arrays.items()}


def make_plan(arrays: dict[str, np.ndarray], n: int, n_in: int, n_out: int, act: int) -> Plan:
    """A `Plan` pointing into `arrays` (the caller keeps `arrays` alive as long as the plan)."""
    return Plan(n, n_in, n_out, act, *(arrays[name].ctypes.data for name, _ in Plan._fields_[4:]))


# ------------------------------------------------------------------------------------------------------------
# Calls.
def _ptr(t: torch.Tensor | None) -> int | None:
    return None if t is None else t.data_ptr()


def forward(plan: Plan, values: torch.Tensor, xs: torch.Tensor, h0: torch.Tensor, drives: torch.Tensor | None):
    """xs (T, B, n_in), h0 (B, n), drives (T, B, n) | None -> ys (T, B, n_out), h_T (B, n), S (T + 1, n, B).

    All contiguous CPU tensors of one dtype (float32 or float64); S holds the internal states, S[0] = h0."""
    T, B = xs.shape[0], xs.shape[1]
    ys = xs.new_empty(T, B, plan.n_out)
    h_T = xs.new_empty(B, plan.n)
    S = xs.new_empty(T + 1, plan.n, B)
    fn = _lib.decentral_forward_f32 if xs.dtype == torch.float32 else _lib.decentral_forward_f64
    fn(ctypes.addressof(plan), values.data_ptr(), xs.data_ptr(), h0.data_ptr(), _ptr(drives), T, B,
       ys.data_ptr(), h_T.data_ptr(), S.data_ptr())
    return ys, h_T, S


def backward(plan: Plan, values: torch.Tensor, xs: torch.Tensor, S: torch.Tensor, gys: torch.Tensor | None,
             gh: torch.Tensor | None, need_values: bool, need_xs: bool, need_h0: bool, need_drives: bool):
    """Backward of `forward` -> (g_values, g_xs, g_h0, g_drives), each None where not needed."""
    T, B, n = xs.shape[0], xs.shape[1], plan.n
    g_values = values.new_empty(values.shape[0]) if need_values else None
    g_xs = xs.new_empty(xs.shape) if need_xs else None
    g_h0 = xs.new_empty(B, n) if need_h0 else None
    g_drives = xs.new_empty(T, B, n) if need_drives else None
    fn = _lib.decentral_backward_f32 if xs.dtype == torch.float32 else _lib.decentral_backward_f64
    fn(ctypes.addressof(plan), values.data_ptr(), xs.data_ptr(), S.data_ptr(), _ptr(gys), _ptr(gh), T, B,
       values.shape[0], _ptr(g_values), _ptr(g_xs), _ptr(g_h0), _ptr(g_drives))
    return g_values, g_xs, g_h0, g_drives
