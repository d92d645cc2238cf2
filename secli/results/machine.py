"""Name the machine a benchmark ran on, CPU model included: speeds differ by host, so a record
without the model cannot be compared with another."""

from __future__ import annotations

import os
import platform

_VECTOR_FLAGS = ("avx2", "avx512f")


def cpu_model(cpuinfo: str = "/proc/cpuinfo") -> str:
    """The CPU's model name and which of AVX2 and AVX-512F it has, e.g. "Intel(R) Xeon(R)
    Processor @ 2.00GHz (avx2, avx512f)"; `platform.processor()` (or "unknown CPU") where
    /proc/cpuinfo is not readable."""
    try:
        with open(cpuinfo) as f:
            text = f.read()
    except OSError:
        return platform.processor() or "unknown CPU"
    fields: dict[str, str] = {}
    for line in text.splitlines():
        key, sep, value = line.partition(":")
        if sep and key.strip() not in fields:
            fields[key.strip()] = value.strip()
    name = fields.get("model name") or platform.processor() or "unknown CPU"
    flags = set(fields.get("flags", "").split())
    vector = [f for f in _VECTOR_FLAGS if f in flags]
    return f"{name} ({', '.join(vector)})" if vector else name


def describe_machine() -> str:
    """This machine in one line: architecture, logical cores and CPU model."""
    return f"{platform.machine()}, {os.cpu_count()} cores, {cpu_model()}"
