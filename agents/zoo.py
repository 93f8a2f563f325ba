"""RL Zoo hyperparameter entries, read into algorithm arguments and the environments' preprocessing.

An entry is what an RL Zoo YAML file holds under an environment id (``train/configs/*.yml``
are such files). ``read_entry`` turns one into a ``ZooEntry``: the arguments for the
algorithm's constructor (``policy_kwargs`` and ``replay_buffer_kwargs`` strings such as
``"dict(net_arch=[256, 256], activation_fn=nn.ReLU)"`` evaluated safely, ``lin_<value>``
schedules) and the preprocessing the zoo applies around the environments: ``env_wrapper``
(gymnasium wrappers by dotted class path, kept as picklable specs and imported where the
environment is made), ``normalize`` (VecNormalize) and ``frame_stack`` (VecFrameStack), and
``callback``. ``saved_entry`` and ``saved_stats`` find the entry and the normalisation
statistics a trained model was made with, in this project's run folders and in the zoo's.
Nothing here evaluates arbitrary Python: strings are parsed by ``safe_eval``, and YAML is
read with a safe loader that knows only the zoo's ``OrderedDict`` tag.
"""

from __future__ import annotations

import ast
import importlib
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

if TYPE_CHECKING:
    import gymnasium as gym

OWN_KEYS = ("n_timesteps", "n_envs", "policy", "env_kwargs")  # read here, not given to the algorithm
PREPROCESSING_KEYS = ("normalize", "frame_stack", "env_wrapper", "callback")
# Keys the zoo reads that have no counterpart here: a one-line error instead of a TypeError in SB3.
UNSUPPORTED_KEYS = {
    "vec_env_wrapper": "VecEnv wrappers are not supported (use env_wrapper)",
    "monitor_kwargs": "the Monitor's arguments are fixed",
    "noise_type": "action noise is for continuous actions; the regrasp actions are discrete",
    "noise_std": "action noise is for continuous actions; the regrasp actions are discrete",
}
SCHEDULE_KEYS = ("learning_rate", "clip_range", "clip_range_vf")
STRING_KWARGS_KEYS = ("policy_kwargs", "replay_buffer_kwargs")
VEC_NORMALIZE_KEYS = ("training", "norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon",
                      "norm_obs_keys")
# Where safe_eval resolves attribute names: the prefix as written, and the module it stands for.
NAME_ROOTS = {"nn": "torch.nn", "th.nn": "torch.nn", "torch.nn": "torch.nn", "th.optim": "torch.optim",
              "torch.optim": "torch.optim"}
REPLAY_BUFFERS = {"ReplayBuffer": "stable_baselines3.common.buffers.ReplayBuffer",  # bare names, as the zoo writes them
                  "DictReplayBuffer": "stable_baselines3.common.buffers.DictReplayBuffer",
                  "HerReplayBuffer": "stable_baselines3.HerReplayBuffer"}
ZOO_ORDERED_DICT = "tag:yaml.org,2002:python/object/apply:collections.OrderedDict"

Spec = tuple[str, dict]  # (dotted class path, keyword arguments): picklable, imported where it is used


@dataclass(frozen=True)
class ZooEntry:
    """One environment's entry of an RL Zoo hyperparameter file, ready to use.

    ``algo_kwargs`` go to the algorithm's constructor (besides ``policy``); ``normalize`` is
    VecNormalize's keyword arguments (None: no normalisation); ``frame_stack`` the number of
    stacked observations (None: none); ``env_wrappers`` and ``callbacks`` are (dotted class
    path, keyword arguments) pairs, applied in order.
    """

    n_timesteps: int = 10000
    n_envs: int = 1
    policy: Any = "MultiInputPolicy"
    env_kwargs: dict = field(default_factory=dict)
    algo_kwargs: dict = field(default_factory=dict)
    normalize: dict | None = None
    frame_stack: int | None = None
    env_wrappers: tuple[Spec, ...] = ()
    callbacks: tuple[Spec, ...] = ()

    @property
    def vec_preprocessing(self) -> bool:
        """Whether the environments need VecEnv wrappers (VecNormalize or VecFrameStack)."""
        return self.normalize is not None or self.frame_stack is not None


class _Evaluator:
    """Evaluates the parsed expression of ``safe_eval``; every node it does not know is refused."""

    def __init__(self, text: str):
        self.text = text

    def fail(self, why: str):
        raise ValueError(f"cannot read {self.text!r}: {why}")

    def eval(self, node):
        if isinstance(node, ast.Constant) and isinstance(node.value, (str, int, float, bool, type(None))):
            return node.value
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            value = self.eval(node.operand)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                self.fail("a sign applies to numbers only")
            return -value if isinstance(node.op, ast.USub) else value
        if isinstance(node, ast.List):
            return [self.eval(e) for e in node.elts]
        if isinstance(node, ast.Tuple):
            return tuple(self.eval(e) for e in node.elts)
        if isinstance(node, ast.Dict):
            if any(k is None for k in node.keys):
                self.fail("** in a dict is not allowed")
            try:
                return {self.eval(k): self.eval(v) for k, v in zip(node.keys, node.values)}
            except TypeError:
                self.fail("a dict key must be a number, string or tuple")
        if isinstance(node, ast.Call):
            return self.call(node)
        if isinstance(node, ast.Attribute):
            return self.name(node)
        if isinstance(node, ast.Name):
            self.fail(f"unknown name {node.id!r} (names must be under {', '.join(n + '.' for n in NAME_ROOTS)})")
        self.fail(f"{type(node).__name__} is not allowed")

    def call(self, node: ast.Call):
        func = node.func.id if isinstance(node.func, ast.Name) else None
        if func not in ("dict", "list", "tuple"):
            self.fail(f"only dict(...), list(...) and tuple(...) may be called, not {ast.unparse(node.func)}")
        if any(k.arg is None for k in node.keywords) or any(isinstance(a, ast.Starred) for a in node.args):
            self.fail("* and ** arguments are not allowed")
        args = [self.eval(a) for a in node.args]
        if func == "dict":
            if len(args) > 1 or (args and not isinstance(args[0], dict)):
                self.fail("dict(...) takes keywords, or one dict")
            return {**(args[0] if args else {}), **{k.arg: self.eval(k.value) for k in node.keywords}}
        if node.keywords or len(args) > 1 or (args and not isinstance(args[0], (list, tuple))):
            self.fail(f"{func}(...) takes one list or tuple")
        return (list if func == "list" else tuple)(args[0] if args else ())

    def name(self, node: ast.Attribute):
        parts = []
        while isinstance(node, ast.Attribute):
            parts.append(node.attr)
            node = node.value
        if not isinstance(node, ast.Name):
            self.fail(f"attribute access on {type(node).__name__} is not allowed")
        parts = [node.id, *reversed(parts)]
        root = next((r for r in sorted(NAME_ROOTS, key=len, reverse=True)
                     if parts[:len(r.split("."))] == r.split(".")), None)
        rest = parts[len(root.split(".")):] if root else []
        if root is None or not rest or any(p.startswith("_") for p in rest):
            self.fail(f"{'.'.join(parts)} is not a name under {', '.join(n + '.' for n in NAME_ROOTS)}")
        obj = importlib.import_module(NAME_ROOTS[root])
        for p in rest:
            obj = getattr(obj, p, None)
            if obj is None:
                self.fail(f"{'.'.join(parts)} does not exist")
        if not isinstance(obj, type):
            self.fail(f"{'.'.join(parts)} is not a class")
        return obj


def safe_eval(text: str) -> Any:
    """The value of a Python expression as the RL Zoo writes hyperparameters, evaluated safely.

    Allowed: literals (numbers, strings, True/False/None, lists, tuples, dicts), calls of
    ``dict``/``list``/``tuple``, and classes named under ``nn.``, ``th.nn.``, ``torch.nn.``,
    ``th.optim.`` or ``torch.optim.`` (such as ``nn.ReLU``). Anything else raises a one-line
    ValueError that quotes the text.
    """
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as e:
        raise ValueError(f"cannot read {text!r}: {e.msg}") from None
    return _Evaluator(text).eval(tree.body)


def schedule(value: Any, key: str = "learning_rate") -> Any:
    """A hyperparameter that may be a schedule: ``lin_<v>`` becomes a linear schedule from v to 0 over
    training (progress_remaining * v); numbers and None are returned as they are."""
    if isinstance(value, str):
        m = re.fullmatch(r"lin_(.+)", value.strip())
        try:
            start = float(m.group(1)) if m else None
        except ValueError:
            start = None
        if start is None:
            raise ValueError(f"{key}: {value!r} is neither a number nor a schedule lin_<value>")
        from stable_baselines3.common.utils import LinearSchedule

        return LinearSchedule(start, 0.0, 1.0)  # start + (1 - progress) * (0 - start): progress * start
    if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
        raise ValueError(f"{key}: {value!r} is neither a number nor a schedule lin_<value>")
    return value


def _kwargs(value, key: str) -> dict:
    """A dict given as a mapping or as a string (safe_eval)."""
    if isinstance(value, str):
        value = safe_eval(value)
    if not isinstance(value, Mapping):
        raise ValueError(f"{key} must be a dict or a string such as \"dict(...)\", not {value!r}")  # noqa: TRY004  (one-line error)
    return dict(value)


def class_specs(value: Any, key: str) -> tuple[Spec, ...]:
    """(dotted class path, keyword arguments) pairs of an ``env_wrapper`` or ``callback`` entry: a dotted path,
    a one-key dict {path: kwargs}, or a list of those (the zoo's forms)."""
    if value is None:
        return ()
    specs = []
    for item in value if isinstance(value, list) else [value]:
        if isinstance(item, Mapping):
            if len(item) != 1:
                raise ValueError(f"{key}: {dict(item)!r} must have one key, the class path (check the indentation)")
            path, kwargs = next(iter(item.items()))
            kwargs = {} if kwargs is None else _kwargs(kwargs, f"{key} {path}")
        else:
            path, kwargs = item, {}
        if not isinstance(path, str) or not re.fullmatch(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)+", path):
            raise ValueError(f"{key}: {path!r} is not a dotted class path such as gymnasium.wrappers.TimeLimit")
        specs.append((path, kwargs))
    return tuple(specs)


def resolve(path: str) -> Any:
    """The class (or other object) at a dotted path such as ``gymnasium.wrappers.TimeLimit``, imported."""
    module, _, name = path.rpartition(".")
    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as e:
        raise ValueError(f"cannot import {path}: {e}") from None


def wrap_env(env: gym.Env, specs: tuple[Spec, ...]) -> gym.Env:
    """The environment inside the wrappers of ``specs`` ((path, kwargs) pairs), the first innermost."""
    for path, kwargs in specs:
        env = resolve(path)(env, **kwargs)
    return env


def _normalize(value, gamma) -> dict | None:
    if isinstance(value, str):
        value = safe_eval(value)
    if value is None or value is False:
        return None
    kwargs = {} if value is True else _kwargs(value, "normalize")
    unknown = sorted(set(kwargs) - set(VEC_NORMALIZE_KEYS))
    if unknown:
        raise ValueError(f"normalize: unknown VecNormalize argument(s) {', '.join(unknown)} "
                         f"(known: {', '.join(VEC_NORMALIZE_KEYS)})")
    if gamma is not None:  # as the zoo does: the returns are normalised with the algorithm's discount
        kwargs["gamma"] = float(gamma)
    return kwargs


def read_entry(entry: Mapping) -> ZooEntry:
    """A hyperparameter entry (one environment's, RL Zoo style) as a ZooEntry; one-line ValueErrors for values
    that cannot be read and for zoo keys without a counterpart here."""
    entry = dict(entry)
    for key, why in UNSUPPORTED_KEYS.items():
        if key in entry:
            raise ValueError(f"{key} is not supported: {why}")
    kwargs = {k: v for k, v in entry.items() if k not in OWN_KEYS + PREPROCESSING_KEYS}
    for key in SCHEDULE_KEYS:
        if key in kwargs:
            kwargs[key] = schedule(kwargs[key], key)
    for key in STRING_KWARGS_KEYS:
        if isinstance(kwargs.get(key), str):
            kwargs[key] = _kwargs(kwargs[key], key)
    if isinstance(kwargs.get("replay_buffer_class"), str):
        name = kwargs["replay_buffer_class"]
        if name not in REPLAY_BUFFERS and "." not in name:
            raise ValueError(f"replay_buffer_class: {name!r} is none of {', '.join(REPLAY_BUFFERS)} nor a dotted path")
        kwargs["replay_buffer_class"] = resolve(REPLAY_BUFFERS.get(name, name))
    if isinstance(kwargs.get("train_freq"), list):  # YAML has no tuples: (n, "step")
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    policy = entry.get("policy", "MultiInputPolicy")
    if isinstance(policy, str) and "." in policy:  # a custom policy class, by its path
        policy = resolve(policy)
    frame_stack = entry.get("frame_stack")
    if frame_stack is not None and (isinstance(frame_stack, bool) or not isinstance(frame_stack, int)
                                    or frame_stack < 1):
        raise ValueError(f"frame_stack must be a positive integer, not {frame_stack!r}")
    env_kwargs = entry.get("env_kwargs") or {}
    if isinstance(env_kwargs, str):
        env_kwargs = _kwargs(env_kwargs, "env_kwargs")
    counts = {}
    for key, default in (("n_timesteps", 10000), ("n_envs", 1)):
        value = entry.get(key, default)
        # The zoo writes n_timesteps as a float (1e6); a fraction or a count below 1 means nothing.
        if isinstance(value, bool) or not isinstance(value, (int, float)) or value != int(value) or value < 1:
            raise ValueError(f"{key} must be a whole number of at least 1, not {value!r}")
        counts[key] = int(value)
    return ZooEntry(n_timesteps=counts["n_timesteps"], n_envs=counts["n_envs"],
                    policy=policy, env_kwargs=dict(env_kwargs), algo_kwargs=kwargs,
                    normalize=_normalize(entry.get("normalize"), entry.get("gamma")),
                    frame_stack=frame_stack, env_wrappers=class_specs(entry.get("env_wrapper"), "env_wrapper"),
                    callbacks=class_specs(entry.get("callback"), "callback"))


class ZooLoader(yaml.SafeLoader):
    """A safe YAML loader that also reads the zoo's saved configurations (an OrderedDict dumped with its Python
    tag) as plain dicts; every other Python tag is still refused."""


def _ordered_dict(loader: ZooLoader, node):
    args = loader.construct_sequence(node, deep=True)  # OrderedDict(*args): one list of [key, value] pairs
    if len(args) != 1 or not all(isinstance(p, list) and len(p) == 2 for p in args[0]):
        raise yaml.constructor.ConstructorError(None, None, "an OrderedDict of [key, value] pairs expected",
                                                node.start_mark)
    return dict(args[0])


ZooLoader.add_constructor(ZOO_ORDERED_DICT, _ordered_dict)


def load_yaml(path: str | Path) -> Any:
    """A YAML file's content, read safely, the zoo's OrderedDict tag included."""
    return yaml.load(Path(path).read_text(), Loader=ZooLoader)  # a SafeLoader subclass


def _checkpoint(path: Path) -> re.Match | None:
    return re.fullmatch(r"(.+)_(\d+)_steps", path.stem)


def saved_entry(model_path: str | Path, env_id: str) -> dict | None:
    """The hyperparameter entry a saved model was trained with, or None: this project's OUT/config.yml
    ({env_id: entry}, beside the model or, for a checkpoint, one folder up) or the zoo's
    <run>/<env_id>/config.yml (the entry itself)."""
    model_path = Path(model_path)
    folder = model_path.parent
    ours = [folder / "config.yml"] + ([folder.parent / "config.yml"] if folder.name == "checkpoints" else [])
    for path in ours:
        if path.is_file():
            table = load_yaml(path)
            if isinstance(table, Mapping) and isinstance(table.get(env_id), Mapping):
                return dict(table[env_id])
    zoo = folder / env_id / "config.yml"
    if zoo.is_file():
        entry = load_yaml(zoo)
        if isinstance(entry, Mapping):
            return dict(entry)
    return None


def saved_stats(model_path: str | Path, env_id: str) -> Path | None:
    """The VecNormalize statistics saved with a model, or None: a checkpoint's own (SB3's
    <prefix>_vecnormalize_<n>_steps.pkl), <model>_vecnormalize.pkl (the best model's),
    vecnormalize.pkl beside the model, or the zoo's <run>/<env_id>/vecnormalize.pkl."""
    model_path = Path(model_path)
    folder, found = model_path.parent, []
    m = _checkpoint(model_path)
    if m:
        found.append(folder / f"{m.group(1)}_vecnormalize_{m.group(2)}_steps.pkl")
    found += [folder / f"{model_path.stem}_vecnormalize.pkl", folder / "vecnormalize.pkl",
              folder / env_id / "vecnormalize.pkl"]
    return next((p for p in found if p.is_file()), None)
