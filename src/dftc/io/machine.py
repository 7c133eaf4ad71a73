"""What machine a measurement ran on, as the documents and benchmarks name it."""
from __future__ import annotations

import platform
from pathlib import Path


def cpu_name() -> str:
    """The CPU's model name (/proc/cpuinfo), else what platform knows."""
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace").splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


# the instruction-set extensions that decide how fast compiled floating-point code runs
_ISA = ("sse4_2", "avx", "avx2", "fma", "avx512f", "avx512dq", "avx512bw", "avx512vl", "avx512_fp16", "amx_tile")


def instruction_sets() -> list[str]:
    """The vector and FMA extensions the CPU reports (/proc/cpuinfo flags), in a fixed order."""
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace").splitlines():
            if line.lower().startswith("flags"):
                have = set(line.split(":", 1)[1].split())
                return [f for f in _ISA if f in have]
    except OSError:
        pass
    return []


def describe() -> dict:
    """What a benchmark's figures depend on: CPU, cores, instruction sets, what LLVM compiles for,
    and the versions of Python and of the libraries in the measured loops."""
    import importlib.metadata as md
    import os
    import sys
    out = {"cpu": cpu_name(), "cpus": os.cpu_count(), "instruction_sets": instruction_sets(),
           "python": sys.version.split()[0]}
    try:
        import llvmlite.binding as llvm
        out["llvm_host_cpu"] = llvm.get_host_cpu_name()
    except Exception:                  # llvmlite missing or unable to tell: not a measurement
        pass
    for dist in ("numpy", "numba", "llvmlite", "scipy", "mujoco", "pin", "dask", "pyarrow"):
        try:
            out[dist] = md.version(dist)
        except md.PackageNotFoundError:
            pass
    return out
