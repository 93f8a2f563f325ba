"""Expert episodes as a Minari dataset: the command writes them, they replay on the recovered environment,
and a taken id, a wrong expert or a missing minari is one line."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys

import numpy as np
import pytest

from agents.cli import main

minari = pytest.importorskip("minari")
pytest.importorskip("h5py")  # minari's HDF5 storage

# The module fixture writes the dataset in a process of its own: the module runs on one test worker.
pytestmark = pytest.mark.xdist_group("test_minari")

ID = "regrasp/l_block/single-v0"
SINGLE = ["export-minari", "--env", "SingleArmRegrasp-v0", "--object", "l_block", "--expert", "single"]


@pytest.fixture(scope="module")
def datasets(cache, tmp_path_factory):
    """The Minari folder (MINARI_DATASETS_PATH, for the whole module) and the command's output, once it has
    written ID: 3 episodes of the single-arm expert on the L block, seeds 0, 1, 2."""
    root = tmp_path_factory.mktemp("minari")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MINARI_DATASETS_PATH", str(root))
        mp.setenv("REGRASP_GYM_QUIET", "1")
        out = subprocess.run([sys.executable, "-m", "agents.cli", *SINGLE, "--episodes", "3", "--dataset-id", ID],
                             capture_output=True, text=True, env=os.environ, timeout=600, check=False)
        assert out.returncode == 0, out.stderr
        yield root, out.stdout


def _one_line(capsys) -> str:
    """The one line a refusal printed on stderr (pybullet's banner aside)."""
    err = [line for line in capsys.readouterr().err.splitlines()
           if line.strip() and not line.startswith("pybullet build time")]
    assert len(err) == 1 and "Traceback" not in err[0], err
    return err[0]


def _seeds(dataset) -> list[int]:
    return [int(m["seed"]) for m in dataset.storage.get_episode_metadata(dataset.episode_indices)]


def test_the_command_writes_the_expert_episodes(datasets):
    root, stdout = datasets
    assert stdout.startswith(f"{ID}: 3 episodes") and str(root) in stdout
    dataset = minari.load_dataset(ID)
    assert dataset.total_episodes == 3 and _seeds(dataset) == [0, 1, 2]
    episodes = list(dataset.iterate_episodes())
    assert dataset.total_steps == sum(len(e.actions) for e in episodes)
    successes = 0
    for e in episodes:
        n = len(e.actions)
        assert all(len(v) == n + 1 for v in e.observations.values())  # the reset's observation, then each step's
        assert len(e.rewards) == len(e.terminations) == len(e.truncations) == n
        ends = e.terminations | e.truncations
        assert ends[-1] and not ends[:-1].any()  # it stops where the episode ended, not before, not after
        assert len(e.infos["is_success"]) == len(e.infos["action_mask"]) == n + 1
        successes += bool(e.infos["is_success"][-1])
    assert f"({successes} successful)" in stdout
    meta = dataset.storage.metadata
    assert meta["algorithm_name"] == "regrasp-gym single planner"
    assert all(w in meta["description"] for w in ("SingleArmRegrasp-v0", "l_block", "single expert", "0..2"))
    spec = dataset.spec.env_spec
    assert spec.id == "SingleArmRegrasp-v0" and spec.kwargs == {"object": "l_block"} and spec.max_episode_steps
    assert meta["eval_env_spec"] == meta["env_spec"]


def test_the_episodes_replay_on_the_recovered_environment(datasets):
    dataset = minari.load_dataset(ID)
    env = dataset.recover_environment()  # made from the recorded spec alone
    try:
        for e, seed in zip(dataset.iterate_episodes(), _seeds(dataset), strict=True):
            obs, info = env.reset(seed=seed)
            for key, stored in e.observations.items():
                np.testing.assert_array_equal(obs[key], stored[0])
            for t, action in enumerate(e.actions):
                np.testing.assert_array_equal(info["action_mask"], e.infos["action_mask"][t])
                obs, reward, terminated, truncated, info = env.step(int(action))
                for key, stored in e.observations.items():
                    np.testing.assert_array_equal(obs[key], stored[t + 1], err_msg=f"{key}, step {t}")
                assert (reward, terminated, truncated) == (e.rewards[t], e.terminations[t], e.truncations[t])
                assert info["failure"] == e.infos["failure"][t + 1].decode()
    finally:
        env.close()


def test_a_taken_id_is_refused_in_one_line_and_the_dataset_kept(datasets, capsys):
    root, _ = datasets
    data = root / ID / "data" / "main_data.hdf5"
    before = hashlib.sha256(data.read_bytes()).hexdigest()
    assert main([*SINGLE, "--episodes", "1", "--dataset-id", ID]) == 2
    line = _one_line(capsys)
    assert "already exists" in line and "--overwrite" in line and "regrasp/l_block/single-v1" in line
    assert hashlib.sha256(data.read_bytes()).hexdigest() == before
    assert minari.load_dataset(ID).total_episodes == 3


def test_overwrite_replaces_the_dataset(datasets, capsys):
    other = "regrasp/l_block/replaced-v0"
    assert main([*SINGLE, "--episodes", "1", "--dataset-id", other, "--no-progress"]) == 0
    assert main([*SINGLE, "--episodes", "2", "--seed", "5", "--dataset-id", other, "--overwrite", "--no-progress"]) == 0
    assert "replaced the old dataset" in capsys.readouterr().out
    dataset = minari.load_dataset(other)
    assert dataset.total_episodes == 2 and _seeds(dataset) == [5, 6]


@pytest.mark.parametrize("env,expert,says", [
    ("SingleArmRegrasp-v0", "dual", "the dual expert needs the dual-arm environment"),
    ("SingleArmRegrasp-v0", "mixed", "the mixed expert needs the dual-arm environment"),
    ("DualArmRegrasp-v0", "single", "the single expert needs the single-arm environment"),
])
def test_an_expert_for_the_other_environment_is_one_line(datasets, capsys, env, expert, says):
    root, _ = datasets
    argv = ["export-minari", "--env", env, "--object", "l_block", "--expert", expert, "--episodes", "1",
            "--dataset-id", "regrasp/l_block/wrong-v0"]
    assert main(argv) == 2
    assert says in _one_line(capsys)
    assert not (root / "regrasp" / "l_block" / "wrong-v0").exists()


def test_an_id_without_a_version_is_one_line(datasets, capsys):
    assert main([*SINGLE, "--episodes", "1", "--dataset-id", "regrasp/l_block/single"]) == 2
    assert "has no version" in _one_line(capsys)


def test_without_minari_it_says_how_to_install_it(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "minari", None)  # import minari now raises ImportError
    assert main([*SINGLE, "--episodes", "1", "--dataset-id", ID]) == 2
    assert "pip install 'regrasp-gym[minari]'" in _one_line(capsys)
