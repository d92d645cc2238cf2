"""Pipeline files: YAML loading, `--set` overrides, validation against the schema, dumping.

    cfg = load_pipeline("pipelines/four_rooms_nav.yaml", ["train.updates=10"])
    text = dump_yaml(cfg)  # fully resolved: every default filled in
    assert config_from_dict(yaml.safe_load(text)) == cfg

Every problem with the user's input raises `secli.errors.UserError` with one line naming the
source, the dotted key path, the bad value and what is allowed.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import functools
import importlib.util
import math
import operator
import re
import reprlib
import types
import typing
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from secli.config.fields import REQUIRED
from secli.config.methods import METHODS, MethodConfig
from secli.config.schema import EnvConfig, PipelineConfig
from secli.config.shipped import resolve as resolve_pipeline
from secli.errors import UserError

_BOUNDS = {
    "gt": (operator.gt, ">"),
    "ge": (operator.ge, ">="),
    "lt": (operator.lt, "<"),
    "le": (operator.le, "<="),
}
_SWITCHABLE = ("env", "method")  # sections whose `id` picks the schema of their other keys
_SCIENTIFIC = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+")  # YAML 1.1 reads 1e-3 as a str


def _cross_section_problems(cfg: PipelineConfig) -> Iterator[tuple[str, str]]:
    """(field, message) for each rule that ties sections together (imports the env's module)."""
    from secli.core.tasks import known_tasks, resolve_task
    from secli.envs import env_class

    env = env_class(cfg.env.id)
    for extra in env.extras:
        if importlib.util.find_spec(extra) is None:
            yield (
                "env.id",
                f"{cfg.env.id} needs the optional {extra} extra: pip install -e '.[{extra}]'",
            )
    if cfg.train.tensorboard and importlib.util.find_spec("tensorboardX") is None:
        yield (
            "train.tensorboard",
            "needs the optional tensorboard extra: pip install -e '.[tensorboard]'"
            " (or set train.tensorboard=false)",
        )
    if env.image_shape is None:
        for path, value in (
            ("method.net", getattr(cfg.method, "net", "mlp")),
            ("eval.posterior_net", cfg.eval.posterior_net),
            ("hier_policy.net", cfg.hier_policy.net),
        ):
            if value == "keypoint":
                yield (
                    path,
                    f"keypoint networks read images; {cfg.env.id} declares no image_shape"
                    " (use mlp)",
                )
    yield from cfg.method.env_problems(env)
    if "hier_policy" in cfg.stages and resolve_task(cfg.env.id, cfg.hier_policy.task) is None:
        known = known_tasks(cfg.env.id)
        yield "hier_policy.task", f"no task {cfg.hier_policy.task!r} for env {cfg.env.id}; {known}"


def load_pipeline(
    path: str | Path, overrides: Iterable[str] = (), note: Callable[[str], None] | None = None
) -> PipelineConfig:
    """Read, override (`KEY=VALUE` strings, as given to `--set`) and validate a pipeline file,
    or the shipped pipeline of that name (`secli.config.shipped`); `note` receives one line per
    notice (see `config_from_dict`)."""
    source = str(path)
    try:
        text = resolve_pipeline(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise UserError(f"{source}: no such file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise UserError(f"{source}: cannot read: {getattr(e, 'strerror', None) or e}") from e
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)
    except yaml.YAMLError as e:
        raise UserError(f"{source}: {_yaml_problem(e)}") from e
    if data is None:
        raise UserError(f"{source}: file is empty; expected a mapping with name, env, method")
    return config_from_dict(data, source, overrides, note)


def config_from_dict(
    data: Any,
    source: str = "<dict>",
    overrides: Iterable[str] = (),
    note: Callable[[str], None] | None = None,
) -> PipelineConfig:
    """Validate plain data (a parsed pipeline, or a run's saved config) into a `PipelineConfig`.

    An override that switches `method.id` away from the file's method gives the new method its
    own defaults (the file's `method:` keys are dropped) and a fair budget: with `train.minutes`
    set, that wall clock (the file's `train.updates`, chosen for the other method, is lifted
    unless given with --set too).  The run is renamed `<name>_<new id>` unless `name` is set too,
    so the two methods' runs never share a run directory; `note` gets one line saying all this.
    """
    validator = _Validator(source)
    data = copy.deepcopy(validator.mapping(data, ""))
    keys, switched_from = _apply_overrides(data, overrides, source)
    validator.overridden = keys
    renamed = switched_from is not None and "name" not in keys and isinstance(data.get("name"), str)
    if renamed:
        data["name"] = f"{data['name']}_{data['method']['id']}"
    cfg = validator.build(PipelineConfig, data, "")
    for name, message in _cross_section_problems(cfg):
        raise validator.fail(name, message)
    if switched_from is None:
        return cfg
    file_updates = cfg.train.updates
    lifted = cfg.train.minutes > 0 and "train.updates" not in keys
    if lifted:
        cfg = dataclasses.replace(cfg, train=dataclasses.replace(cfg.train, updates=NO_CAP))
    if note is not None:
        note(_switch_note(cfg, switched_from, keys, renamed, file_updates, lifted))
    return cfg


NO_CAP = 100_000_000
"""The `train.updates` of a run whose budget is its `train.minutes` alone."""


def _switch_note(
    cfg: PipelineConfig, old: str, keys: Sequence[str], renamed: bool, updates: int, lifted: bool
) -> str:
    """The one-line notice of a --set that switched method.id from `old` to `cfg.method.id`."""
    new = cfg.method.id
    line = f"method.id {old} -> {new}: {new} trains with its own defaults, not the file's method"
    line += " keys (`secli validate --print` shows them)"
    if renamed:
        line += f"; the run is named {cfg.name}"
    if lifted:
        line += (
            f"; its budget is train.minutes={cfg.train.minutes:g}, as {old}'s (the file's"
            f" train.updates={updates}, chosen for {old}, is lifted)"
        )
        if getattr(cfg.method, "actor_lr_decay", None) == "updates":
            line += (
                f"; {new}'s actor rates decay over train.updates, so give it --set"
                " train.updates=N too (its length in that time)"
            )
    elif "train.updates" not in keys:
        line += (
            f"; train.updates={updates} was chosen for {old}: to compare methods at equal wall"
            " clock give each the same --set train.minutes=M and a train.updates it will not"
            " reach"
        )
    return line


def config_to_dict(cfg: PipelineConfig) -> dict[str, Any]:
    """The fully resolved config as plain YAML-able data; `config_from_dict` reads it back."""
    return _plain(cfg)


def dump_yaml(cfg: PipelineConfig) -> str:
    """The fully resolved config as YAML text (lists in flow style)."""
    return yaml.dump(config_to_dict(cfg), Dumper=_Dumper, sort_keys=False)


class _Dumper(yaml.SafeDumper):
    pass


_Dumper.add_representer(
    list, lambda d, v: d.represent_sequence("tag:yaml.org,2002:seq", v, flow_style=True)
)


def _plain(value: Any) -> Any:
    if isinstance(value, EnvConfig):
        return {"id": value.id, **_plain(value.params)}
    if dataclasses.is_dataclass(value):
        head = {"id": value.id} if isinstance(value, MethodConfig) else {}
        head = {"form": value.form} if hasattr(value, "form") else head
        return head | {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def _apply_overrides(
    data: dict, overrides: Iterable[str], source: str
) -> tuple[tuple[str, ...], str | None]:
    """Apply `KEY=VALUE` overrides to `data` in place; returns the keys set, and the file's
    `method.id` if they switched it to another method (else None).

    Setting `env.id` or `method.id` to a new id drops that section's other keys unless they were
    also given with --set: they were written for the old id.
    """
    method = data.get("method")
    file_method = method.get("id") if isinstance(method, dict) else None
    keys = []
    for item in overrides:
        key, eq, text = item.partition("=")
        parts = key.strip().split(".")
        if not eq or not all(parts):
            raise UserError(f"{source}: --set {item!r}: expected KEY=VALUE, e.g. train.updates=10")
        try:
            value = yaml.load(text, Loader=_UniqueKeyLoader)
        except DuplicateKeyError as e:
            raise UserError(f"{source}: --set {item!r}: VALUE {e.problem}") from e
        except yaml.YAMLError as e:
            raise UserError(f"{source}: --set {item!r}: VALUE is not valid YAML") from e
        node = data
        for i, part in enumerate(parts[:-1]):
            if node.get(part) is None:
                node[part] = {}
            if i == 1 and isinstance(node[part], str) and part in _variants(data):
                node[part] = {"form": node[part]}  # `critic: mlp` + critic.steps=3
            node = node[part]
            if not isinstance(node, dict):
                where = ".".join(parts[: i + 1])
                raise UserError(f"{source}: --set {item!r}: {where} is not a mapping")
        if parts[1:] == ["id"] and parts[0] in _SWITCHABLE and node.get("id") != value:
            # The file's other keys belong to its own env/method: keep only the --set ones.
            node = data[parts[0]] = {k: v for k, v in node.items() if f"{parts[0]}.{k}" in keys}
        node[parts[-1]] = value
        keys.append(".".join(parts))
    method = data.get("method")
    now = method.get("id") if isinstance(method, dict) else None
    switched = isinstance(file_method, str) and now != file_method and now in METHODS
    return tuple(keys), file_method if switched else None


class _Validator:
    """Builds config dataclasses from plain data; raises `UserError` on the first problem."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.overridden: tuple[str, ...] = ()

    def fail(self, path: str, message: str) -> UserError:
        where = f"{path}: " if path else ""
        by_set = " (from --set)" if self.by_set(path) else ""
        return UserError(f"{self.source}: {where}{message}{by_set}")

    def by_set(self, path: str) -> bool:
        """Whether key `path` (or a section holding it) was given with --set."""
        return any(path == k or path.startswith((k + ".", k + "[")) for k in self.overridden)

    def origin(self, path: str) -> str:
        """Where key `path` was given: "from --set" or "in the file"."""
        return "from --set" if self.by_set(path) else "in the file"

    def mapping(self, data: Any, path: str) -> dict:
        if not isinstance(data, dict):
            where = "" if path else " at the top level"
            raise self.fail(path, f"expected a mapping{where}, got {_typed(data)}")
        return data

    def keys(self, data: dict, valid: Sequence[str], path: str) -> None:
        for key in data:
            if key not in valid:
                raise self.fail(
                    _join(path, str(key)),
                    f"unknown key{_did_you_mean(key, valid)}; valid keys: {', '.join(valid)}",
                )

    def registered_id(self, data: dict, known: Sequence[str], path: str) -> str:
        where = _join(path, "id")
        if "id" not in data:
            raise self.fail(where, f"missing required key; one of: {', '.join(known)}")
        if data["id"] not in known:
            raise self.fail(
                where,
                f"unknown {path} {_show(data['id'])}{_did_you_mean(data['id'], known)};"
                f" valid: {', '.join(known)}",
            )
        return data["id"]

    def build(self, cls: type, data: Any, path: str) -> Any:
        """Validate mapping `data` against dataclass `cls` (None reads as {}) and construct it."""
        data = self.mapping({} if data is None else data, path)
        if cls is EnvConfig:
            return self.env(data, path)
        if cls is MethodConfig:
            cls = METHODS[self.registered_id(data, list(METHODS), path)]
            data = {k: v for k, v in data.items() if k != "id"}
        data = self.fold_aliases(cls, data, path)
        fields = dataclasses.fields(cls)
        self.keys(data, [f.name for f in fields], path)
        hints = _hints(cls)
        kwargs = {}
        for f in fields:
            where = _join(path, f.name)
            if f.name in data:
                kwargs[f.name] = self.value(hints[f.name], f.metadata, data[f.name], where)
            elif f.default is REQUIRED:
                raise self.fail(where, f"missing required key ({f.metadata['doc']})")
        built = cls(**kwargs)
        for name, message in getattr(built, "problems", lambda: ())():
            raise self.fail(_join(path, name), message)
        return built

    def fold_aliases(self, cls: type, data: dict, path: str) -> dict:
        """`data` with each flat alias key of `cls` (`critic_rate: 0.3`) moved into its variant
        setting (`critic: {form: linear, rate: 0.3}`).

        An alias that the chosen form does not use means nothing and fails, except in a config
        written in full by an earlier version (it names every alias of that setting, the unused
        ones at their defaults): those are dropped, as that version ignored them.  An alias and
        its grouped key given different values fail too, wherever each was given (the file or
        --set): neither spelling wins over the other.
        """
        aliases: dict[str, tuple[str, str]] = getattr(cls, "aliases", {})
        if not any(key in data for key in aliases):
            return data
        data = dict(data)
        fields = {f.name: f for f in dataclasses.fields(cls)}
        for group in dict.fromkeys(setting for setting, _ in aliases.values()):
            keys = [k for k, (setting, _) in aliases.items() if setting == group]
            present = [k for k in keys if k in data]
            if not present:
                continue
            raw = data.get(group, fields[group].default.form)
            node = {"form": raw} if isinstance(raw, str) else raw
            forms = {c.form: c for c in typing.get_args(_hints(cls)[group])}
            variant = forms.get(node.get("form")) if isinstance(node, dict) else None
            if variant is None:  # not a mapping or no such form: `variant` says so
                for key in present:
                    del data[key]
                continue
            node = dict(node)
            used = {f.name for f in dataclasses.fields(variant)}
            for key in present:
                sub, value = aliases[key][1], data.pop(key)
                if sub not in used:
                    if len(present) == len(keys):  # an earlier version's full config
                        continue
                    owner = next(f for f, c in forms.items() if sub in _field_names(c))
                    raise self.fail(
                        _join(path, key),
                        f"means nothing with {group}: {variant.form} (it is the {sub} of"
                        f" {group}: {owner}); remove it, or set {group}: {owner}",
                    )
                if sub in node and node[sub] != value:  # in the file, by --set or one each
                    flat, grouped = _join(path, key), _join(path, f"{group}.{sub}")
                    raise UserError(
                        f"{self.source}: {flat}: given twice, as {key} and as {group}.{sub}, with"
                        f" different values: {flat}={_show(value)} ({self.origin(flat)}),"
                        f" {grouped}={_show(node[sub])} ({self.origin(grouped)}); keep one"
                        f" (the grouped spelling is {group}.{sub})"
                    )
                node[sub] = value
            data[group] = node
        return data

    def variant(self, forms: tuple[type, ...], value: Any, path: str) -> Any:
        """Build a variant setting: its form's name (`linear`) or a mapping `{form: F, key: v}`
        whose other keys are that form's fields (no `form`: the first form, the default)."""
        by_form = {c.form: c for c in forms}
        names = ", ".join(by_form)
        if isinstance(value, str):
            value = {"form": value}
            where = path
        elif isinstance(value, dict):
            where = _join(path, "form")
            value = {"form": forms[0].form, **value}
        else:
            raise self.fail(
                path, f"expected one of {names} or a mapping with form, got {_typed(value)}"
            )
        form = value["form"]
        if form not in by_form:
            raise self.fail(
                where,
                f"expected one of {names}, got {_show(form)}{_did_you_mean(form, by_form)}",
            )
        cls = by_form[form]
        for key in value:
            owner = next((f for f, c in by_form.items() if key in _field_names(c)), None)
            if key != "form" and key not in _field_names(cls) and owner is not None:
                raise self.fail(
                    _join(path, str(key)),
                    f"a key of form {owner}, means nothing with form {form}; remove it, or set"
                    f" {path.rsplit('.', 1)[-1]}: {owner}",
                )
        return self.build(cls, {k: v for k, v in value.items() if k != "form"}, path)

    def env(self, data: dict, path: str) -> EnvConfig:
        from secli.envs import env_class, list_envs, param_defaults

        if isinstance(data.get("id"), str):  # resolve (and register) ids such as module:Class
            try:
                env_class(data["id"])
            except UserError as e:
                raise self.fail(_join(path, "id"), str(e)) from None
            except KeyError:
                pass  # no such id: registered_id says so, with the known ones
        env_id = self.registered_id(data, list_envs(), path)
        defaults = param_defaults(env_id)
        rules = getattr(env_class(env_id), "param_rules", {})
        self.keys(data, ["id", *defaults], path)
        params = {
            name: self.value(_hint_of(d), rules.get(name, {}), data[name], _join(path, name))
            if name in data
            else d
            for name, d in defaults.items()
        }
        for name, message in env_class(env_id).param_problems(params):
            raise self.fail(_join(path, name), message)
        return EnvConfig(id=env_id, params=params)

    def value(self, hint: Any, rules: Mapping[str, Any], value: Any, path: str) -> Any:
        """Check `value` against type `hint` and the constraints in `rules`; return it converted."""
        if dataclasses.is_dataclass(hint):
            return self.build(hint, value, path)
        if _is_variant(hint):
            return self.variant(typing.get_args(hint), value, path)
        if typing.get_origin(hint) is tuple:
            args = typing.get_args(hint)
            variable = len(args) == 2 and args[1] is Ellipsis
            if not isinstance(value, list | tuple):
                what = f"of {_name(args[0])}" if variable else f"of {len(args)} values"
                raise self.fail(path, f"expected a list {what}, got {_typed(value)}")
            if not variable and len(value) != len(args):
                raise self.fail(path, f"expected a list of {len(args)} values, got {_show(value)}")
            elems = [args[0]] * len(value) if variable else args
            return tuple(
                self.value(h, rules, v, f"{path}[{i}]")
                for i, (h, v) in enumerate(zip(elems, value, strict=True))
            )
        value = self.scalar(hint, value, path)
        self.constraints(rules, value, path)
        return value

    def scalar(self, hint: Any, value: Any, path: str) -> Any:
        if hint is Any:
            return value
        if hint is float and isinstance(value, str) and _SCIENTIFIC.fullmatch(value):
            value = float(value)
        if isinstance(value, bool) and hint is not bool:  # bool is an int, but not a number
            raise self.fail(path, f"expected {_name(hint)}, got {_typed(value)}")
        if hint is float and isinstance(value, int | float):
            if not math.isfinite(value):
                raise self.fail(path, f"expected a finite number, got {value}")
            return float(value)
        if not isinstance(value, hint):
            raise self.fail(path, f"expected {_name(hint)}, got {_typed(value)}")
        return value

    def constraints(self, rules: Mapping[str, Any], value: Any, path: str) -> None:
        choices = rules.get("choices")
        if choices is not None and value not in choices:
            raise self.fail(
                path,
                f"expected one of {', '.join(map(str, choices))}, got {_show(value)}"
                f"{_did_you_mean(value, choices)}",
            )
        pattern = rules.get("pattern")
        if pattern is not None and isinstance(value, str) and not re.fullmatch(pattern, value):
            raise self.fail(path, f"expected a string matching {pattern}, got {_show(value)}")
        if isinstance(value, str):
            return
        bounds = [(op, rules[op]) for op in _BOUNDS if rules.get(op) is not None]
        if not all(_BOUNDS[op][0](value, bound) for op, bound in bounds):
            # A size's cap (an `le` with a `why`) is said, with why, only to a value above it.
            capped = bool(rules.get("why")) and not _BOUNDS["le"][0](value, rules["le"])
            if rules.get("why") and not capped:
                bounds = [(op, bound) for op, bound in bounds if op != "le"]
            kind = "an integer" if isinstance(value, int) else "a number"
            allowed = " and ".join(f"{_BOUNDS[op][1]} {bound}" for op, bound in bounds)
            why = f" ({rules['why']})" if capped else ""
            raise self.fail(path, f"expected {kind} {allowed}, got {value}{why}")


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _field_names(cls: type) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(cls))


def _variants(data: dict) -> tuple[str, ...]:
    """The variant settings of the method `data` names (none if it names no known one)."""
    method = data.get("method")
    cls = METHODS.get(method.get("id")) if isinstance(method, dict) else None
    hints = _hints(cls) if isinstance(cls, type) else {}
    return tuple(name for name, hint in hints.items() if _is_variant(hint))


def _is_variant(hint: Any) -> bool:
    """Whether `hint` is a union of variant dataclasses (each with a `form` class variable)."""
    args = typing.get_args(hint)
    return (
        isinstance(hint, types.UnionType)
        and bool(args)
        and all(dataclasses.is_dataclass(a) and hasattr(a, "form") for a in args)
    )


def _hint_of(default: Any) -> Any:
    """The type an env `Params` field takes, judged from its default."""
    if isinstance(default, tuple):
        return tuple[tuple(_hint_of(d) for d in default)] if default else tuple[Any, ...]
    return next((t for t in (bool, int, float, str) if isinstance(default, t)), Any)


class DuplicateKeyError(yaml.YAMLError):
    """A mapping of a YAML document gives one key twice (`_UniqueKeyLoader`)."""

    def __init__(self, key: Any, line: int, first: int) -> None:
        self.problem = (
            f"gives key {_show(key)} twice (first at line {first}), and YAML would keep only"
            " the last one silently; remove or merge one of them"
        )
        super().__init__(f"line {line}: {self.problem}")


class _UniqueKeyLoader(yaml.SafeLoader):
    """PyYAML's safe loader, except that a mapping giving one key twice is a `DuplicateKeyError`
    naming the key and the line of the second one.  A key that a merge (`<<: *base`) brings in
    may still be set beside it: that is an override YAML defines."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key, line = self.construct_object(key_node, deep=True), key_node.start_mark.line + 1
            try:
                if key in seen:
                    raise DuplicateKeyError(key, line, seen[key])
                seen[key] = line
            except TypeError:  # an unhashable key: the base class says so
                continue
        return super().construct_mapping(node, deep)


def _yaml_problem(e: yaml.YAMLError) -> str:
    """'line N: malformed YAML: what (while doing what at line M)' from a PyYAML error; a
    duplicate key's own line (`DuplicateKeyError`)."""
    if isinstance(e, DuplicateKeyError):
        return str(e)
    mark, context = getattr(e, "problem_mark", None), getattr(e, "context", None)
    text = f"line {mark.line + 1}: " if mark else ""
    text += f"malformed YAML: {getattr(e, 'problem', None) or e}"
    if context:
        at = getattr(e, "context_mark", None)
        text += f" ({context}{f' at line {at.line + 1}' if at else ''})"
    return text


def _name(hint: Any) -> str:
    return getattr(hint, "__name__", str(hint))


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _brief_repr() -> reprlib.Repr:
    """A repr that renders at most a few items per level and 3 levels: bounded work and length
    even for a YAML alias bomb, whose expansion is exponential in the file's size."""
    brief = reprlib.Repr()
    brief.maxlevel, brief.maxlist, brief.maxdict, brief.maxtuple = 3, 4, 4, 4
    brief.maxstring = brief.maxother = 40
    return brief


_BRIEF = _brief_repr()


def _show(value: Any) -> str:
    text = _BRIEF.repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _typed(value: Any) -> str:
    if value is None:
        return "null"
    name = {dict: "mapping", list: "list"}.get(type(value), type(value).__name__)
    return f"{name} {_show(value)}"


def _did_you_mean(value: Any, valid: Iterable[Any]) -> str:
    if not isinstance(value, str | int | float):  # str() of a nested value costs its full size
        return ""
    close = difflib.get_close_matches(str(value), [str(v) for v in valid], n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""
