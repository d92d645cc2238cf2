"""The machine named in benchmark records carries the CPU model and its vector extensions."""

from secli.run.machine import cpu_model, describe_machine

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


def test_unreadable_cpuinfo_still_names_a_cpu(tmp_path):
    assert cpu_model(str(tmp_path / "missing"))  # platform.processor() or "unknown CPU"


def test_describe_machine_has_cores_and_model():
    line = describe_machine()
    assert " cores, " in line and line.split(" cores, ", 1)[1]
