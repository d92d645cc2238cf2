"""Pipeline configuration: the schema (`schema`, `methods`), and reading and validating it
(`validate`).  No module here imports JAX at import time."""

from secli.config.fields import REQUIRED, param
from secli.config.methods import (
    METHODS,
    GCRLConfig,
    MethodConfig,
    RIGConfig,
    SkillsetEmpowermentConfig,
    VICConfig,
)
from secli.config.schema import (
    STAGES,
    EnvConfig,
    EvalConfig,
    HierPolicyConfig,
    PipelineConfig,
    TrainConfig,
    VisualizeConfig,
)
from secli.config.validate import config_from_dict, config_to_dict, dump_yaml, load_pipeline

__all__ = [
    "METHODS",
    "REQUIRED",
    "STAGES",
    "EnvConfig",
    "EvalConfig",
    "GCRLConfig",
    "HierPolicyConfig",
    "MethodConfig",
    "PipelineConfig",
    "RIGConfig",
    "SkillsetEmpowermentConfig",
    "TrainConfig",
    "VICConfig",
    "VisualizeConfig",
    "config_from_dict",
    "config_to_dict",
    "dump_yaml",
    "load_pipeline",
    "param",
]
