"""Expert episodes written as a Minari dataset, for offline reinforcement learning and imitation.

The episodes are played by an expert (``agents.experts``) through ``env.step`` on seeded resets
and stored as played: every action, failed ones included, up to the step that terminates or
truncates the episode. The dataset records the environment's spec (id, keyword arguments such
as ``object``, the step limit), so that ``dataset.recover_environment()`` makes the same
environment again, and replaying an episode's actions after ``reset(seed=episode seed)`` gives
its stored observations.

minari is an optional dependency (``pip install 'regrasp-gym[minari]'``): it is imported when an
export runs, not with this module.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import shutil
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from planners import __version__
from planners.objects import BUILTIN_OBJECTS

from .experts import EXPERTS, check_expert

if TYPE_CHECKING:
    from minari import MinariDataset

INSTALL = "pip install 'regrasp-gym[minari]'"
# The step infos kept: a fixed set of keys with one shape, as Minari stores infos (the environment's
# own info also holds contacts, a list whose length varies).
INFO_KEYS = ("is_success", "failure", "action_mask")
AUTHOR = "regrasp-gym developers"


class DatasetExists(ValueError):
    """A dataset with this id is already in the local Minari folder (and overwriting was not asked for)."""

    def __init__(self, dataset_id: str, path: Path):
        self.dataset_id, self.path, self.suggestion = dataset_id, path, next_version(dataset_id)
        super().__init__(f"a Minari dataset {dataset_id} already exists at {path}: give a new id "
                         f"(say {self.suggestion}) or overwrite=True")


@dataclass(frozen=True)
class Export:
    """What an export wrote: the dataset, where it lies, its episodes, steps and successful episodes."""

    dataset: MinariDataset
    dataset_id: str
    path: Path
    episodes: int
    steps: int
    successes: int
    seeds: tuple[int, ...]
    replaced: bool  # an older dataset of the same id was deleted first


def require_minari():
    """The minari module, with h5py for its default (HDF5) storage; ImportError saying how to install them."""
    try:
        import h5py  # noqa: F401  (minari writes HDF5 by default, and h5py is only its extra)
        import minari
    except ImportError as e:
        raise ImportError(f"needs minari with h5py ({INSTALL})") from e
    return minari


def next_version(dataset_id: str) -> str:
    """The id with its version one higher (``ns/name-v0`` -> ``ns/name-v1``), or ``-v1`` appended."""
    match = re.search(r"-v(\d+)$", dataset_id)
    return dataset_id[:match.start()] + f"-v{int(match.group(1)) + 1}" if match else f"{dataset_id}-v1"


def check_dataset_id(dataset_id: str) -> None:
    """ValueError unless the id is Minari's ``(namespace/)name-vN`` (the version is required here)."""
    from minari.dataset.minari_dataset import parse_dataset_id

    form = "IDs are (namespace/)name-vN, for example regrasp/l_block/single-v0"
    if not re.search(r"-v\d+$", dataset_id):
        raise ValueError(f"dataset id {dataset_id!r} has no version: {form}")
    try:
        parse_dataset_id(dataset_id)
    except ValueError:
        raise ValueError(f"malformed dataset id {dataset_id!r}: {form}") from None


def export_expert_dataset(env_id: str, object: str, expert: str, episodes: int, dataset_id: str, *, seed: int = 0,
                          scale: float = 1.0, overwrite: bool = False, progress: bool = True) -> Export:
    """Play ``episodes`` expert episodes (reset seeds ``seed`` .. ``seed + episodes - 1``) and write them as the
    Minari dataset ``dataset_id`` under ``MINARI_DATASETS_PATH`` (Minari's default folder when it is unset).

    ``env_id`` is SingleArmRegrasp-v0 or DualArmRegrasp-v0; ``object`` a built-in object or a mesh file
    (recorded as an absolute path), multiplied by ``scale`` (0.001 for a mesh in millimetres);
    ``expert`` single, dual or mixed (its own random seed is ``seed``). Per step the dataset holds
    the Dict observation (positions in m, see ``regrasp_gym.env``), the action index as played, the
    reward, terminated and truncated, and the infos ``is_success``, ``failure`` (why the action did
    nothing, '' when it went through; bytes when read back) and ``action_mask`` (int8). An existing
    dataset of the id is refused (DatasetExists) unless ``overwrite``, which deletes it, but only once
    the new episodes are played. ``progress`` shows a bar in episodes on stderr.
    """
    minari = require_minari()
    check_dataset_id(dataset_id)
    check_expert(env_id, expert)
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    from minari.storage import get_dataset_path

    path = Path(get_dataset_path(dataset_id))
    existed = path.exists()
    if existed and not overwrite:
        raise DatasetExists(dataset_id, path)  # before any episode: minutes of work would be lost
    import gymnasium as gym

    import regrasp_gym  # noqa: F401  (registers the environments)

    # A mesh file by its absolute path, so that recover_environment() finds it from any folder.
    source = object if object in BUILTIN_OBJECTS else str(Path(object).resolve())
    # The scale only where it is not 1, so that the recorded spec holds just what differs from the defaults.
    env = gym.make(env_id, object=source, **({"scale": scale} if scale != 1.0 else {}))
    try:
        policy = EXPERTS[expert](env, seed=seed)
        seeds = tuple(range(seed, seed + episodes))
        buffers = []
        with _bar(len(seeds), dataset_id, progress) as bar:
            for k, s in enumerate(seeds):
                buffers.append(_episode(env, policy, k, s))
                bar.update()
        if existed:
            # minari says what it deleted on stdout, which is the caller's (a --json output, say).
            with contextlib.redirect_stdout(io.StringIO()):
                minari.delete_dataset(dataset_id)
        description = (f"{episodes} episode{'s' if episodes > 1 else ''} of the regrasp-gym {expert} expert (its "
                       f"planner's plan played one primitive per step, failed actions included) on {env_id} with "
                       f"object {source}"
                       f"{f' (scale {scale:g})' if scale != 1.0 else ''}; reset "
                       f"seeds {seeds[0]}..{seeds[-1]}, expert seed {seed}. Infos: is_success, failure, "
                       "action_mask.")
        try:
            with warnings.catch_warnings():
                # No e-mail or code permalink to give: minari's reminders of them would be noise.
                warnings.filterwarnings("ignore", message=r"`(author_email|code_permalink)` is set to None")
                dataset = minari.create_dataset_from_buffers(
                    dataset_id, buffers, env=env, eval_env=env.spec, algorithm_name=f"regrasp-gym {expert} planner",
                    author=AUTHOR, description=description, requirements=[f"regrasp-gym=={__version__}"])
        except BaseException:
            shutil.rmtree(path, ignore_errors=True)  # no half-written dataset that blocks the id
            raise
    finally:
        env.close()
    steps = sum(len(b.actions) for b in buffers)
    successes = sum(bool(b.infos["is_success"][-1]) for b in buffers)
    return Export(dataset, dataset_id, path, len(buffers), steps, successes, seeds, existed)


def _episode(env, policy, episode_id: int, seed: int):
    """One episode as a Minari EpisodeBuffer: reset with ``seed``, then the policy's actions until it ends."""
    from minari.data_collector import EpisodeBuffer

    obs, info = env.reset(seed=seed)
    observations = {key: [value] for key, value in obs.items()}
    infos = {key: [info[key]] for key in INFO_KEYS}
    actions, rewards, terminations, truncations = [], [], [], []
    done = False
    while not done:
        action, _ = policy.predict(obs, episode_start=not actions, deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        for key, value in obs.items():
            observations[key].append(value)
        for key in INFO_KEYS:
            infos[key].append(info[key])
        actions.append(int(action))
        rewards.append(float(reward))
        terminations.append(bool(terminated))
        truncations.append(bool(truncated))
        done = terminated or truncated
    return EpisodeBuffer(id=episode_id, seed=seed, observations=observations, actions=actions, rewards=rewards,
                         terminations=terminations, truncations=truncations, infos=infos)


def _bar(total: int, what: str, enabled: bool):
    """A tqdm bar in episodes on stderr (silent when not enabled, or with REGRASP_GYM_QUIET=1)."""
    from tqdm import tqdm

    return tqdm(total=total, unit="episode", desc=what, file=sys.stderr, dynamic_ncols=True,
                disable=not enabled or bool(os.environ.get("REGRASP_GYM_QUIET")))
