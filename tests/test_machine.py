"""The machine named in benchmark records carries the CPU model and its vector extensions."""

import os
import platform

from secli.results.machine import cpu_model, describe_machine

CPUINFO = """processor\t: 0
model name\t: Intel(R) Xeon(R) Processor @ 2.00GHz
flags\t\t: fpu sse2 avx avx2 fma avx512f avx512dq

processor\t: 1
model name\t: Intel(R) Xeon(R) Processor @ 2.00GHz
flags\t\t: fpu sse2 avx avx2 fma avx512f avx512dq
"""


def test_cpu_model_names_the_model_and_vector_flags(tmp_path):
    path = tmp_path / "cpuinfo"
    path.write_text(CPUINFO)
    assert cpu_model(str(path)) == "Intel(R) Xeon(R) Processor @ 2.00GHz (avx2, avx512f)"


def test_cpu_model_without_vector_flags_is_the_name_alone(tmp_path):
    path = tmp_path / "cpuinfo"
    path.write_text("model name\t: Some ARM core\nflags\t: fp asimd\n")
    assert cpu_model(str(path)) == "Some ARM core"


def test_unreadable_cpuinfo_falls_back_to_platform(tmp_path, monkeypatch):
    missing = str(tmp_path / "missing")
    monkeypatch.setattr(platform, "processor", lambda: "x86_64")
    assert cpu_model(missing) == "x86_64"
    monkeypatch.setattr(platform, "processor", lambda: "")
    assert cpu_model(missing) == "unknown CPU"


def test_describe_machine_has_cores_and_model():
    arch, cores, model = describe_machine().split(", ", 2)
    assert arch == platform.machine() and cores == f"{os.cpu_count()} cores" and model
