"""The learned arm-count predictor: single arm or both, for this object and task? (The paper's future work.)

A small torch network reads a task's features (``agents.features``): the object's size and
grasps, the two placements, what each arm reaches at the task's poses, the grasps that
carry over from one to the other, the hand-overs they leave and how much the hands' grasps
overlap. It predicts the probability that single-arm and dual-arm regrasp succeed, the
robot time (s) each would take, and the probability that dual arm is the faster where both
succeed. The decision takes the arm mode more likely to succeed; where both are likely
(p >= 0.5 each), the one more likely to be faster.

The oracle that knows both outcomes takes the mode that succeeds, the faster if both do;
the metrics below compare choices with it.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .features import FEATURE_VERSION, FEATURES, object_context, task_features

MODES = ("single", "dual")
MODEL_VERSION = 2
SHIPPED = Path(__file__).resolve().parent / "models" / "arm_count.pt"


def _torch():
    try:
        import torch
    except ImportError as e:
        raise RuntimeError("the arm-count predictor needs torch: pip install 'regrasp-gym[train]'") from e
    return torch


def _network(n_in: int, hidden: int):
    torch = _torch()
    return torch.nn.Sequential(torch.nn.Linear(n_in, hidden), torch.nn.ReLU(), torch.nn.Linear(hidden, hidden),
                               torch.nn.ReLU(), torch.nn.Linear(hidden, 5))  # logit single, dual; log time each; logit dual faster


@dataclass
class Labels:
    """What the network learns, per task (N tasks): each mode's success probability (N, 2) in [0, 1] and robot
    time (N, 2) s (learned where the mode succeeds), the probability that dual arm is the faster (N,) and the
    weight of that race in the loss (N,), zero where not both modes succeed. Mode 0 single, 1 dual."""

    success: np.ndarray
    time: np.ndarray
    dual_faster: np.ndarray
    race: np.ndarray


@dataclass
class Outcomes:
    """Both modes' outcomes on N tasks: success (N,) and robot time (N,) seconds (meaningful where successful)."""

    single_success: np.ndarray
    dual_success: np.ndarray
    single_time: np.ndarray
    dual_time: np.ndarray

    @classmethod
    def of(cls, arrays: dict, rows=slice(None)) -> Outcomes:
        return cls(arrays["single_success"][rows], arrays["dual_success"][rows],
                   arrays["single_execution_time"][rows], arrays["dual_execution_time"][rows])

    def oracle(self) -> np.ndarray:
        """The oracle's choices (N,): 0 single, 1 dual: the mode that succeeds, the faster if both do."""
        both = self.single_success & self.dual_success
        return np.where(both, (self.dual_time < self.single_time).astype(int),
                        (~self.single_success & self.dual_success).astype(int))

    def decidable(self) -> np.ndarray:
        """Tasks where the choice matters: some mode succeeds (where neither does, both choices fail alike)."""
        return self.single_success | self.dual_success

    def rates(self) -> np.ndarray:
        """Each mode's success (N, 2) as a rate of its one plan: 0 or 1."""
        return np.stack([self.single_success, self.dual_success], axis=1).astype(float)

    def labels(self) -> Labels:
        """One plan per mode and task: successes as 0/1, the race where both succeed."""
        success = self.rates()
        return Labels(success, np.stack([self.single_time, self.dual_time], axis=1),
                      (self.dual_time < self.single_time).astype(float), success.min(axis=1))


def evaluate(choice: np.ndarray, out: Outcomes) -> dict:
    """Accuracy and balanced accuracy against the oracle (on decidable tasks) and the regret: success-rate points
    and mean robot seconds lost against it."""
    choice = np.asarray(choice, dtype=int)
    oracle, d = out.oracle(), out.decidable()
    ok = choice[d] == oracle[d]
    recalls = [ok[oracle[d] == c].mean() for c in (0, 1) if np.any(oracle[d] == c)]
    success = np.where(choice == 1, out.dual_success, out.single_success)
    best = out.single_success | out.dual_success
    time = np.where(choice == 1, out.dual_time, out.single_time)
    best_time = np.where(oracle == 1, out.dual_time, out.single_time)
    both = success & best
    return {"tasks": int(len(choice)), "accuracy": float(ok.mean()) if len(ok) else float("nan"),
            "balanced_accuracy": float(np.mean(recalls)) if recalls else float("nan"),
            "success": float(success.mean()), "oracle_success": float(best.mean()),
            "success_regret": float(100 * (best.mean() - success.mean())),
            "time_regret": float(np.mean(time[both] - best_time[both])) if both.any() else 0.0}


def baselines(features: np.ndarray) -> dict[str, np.ndarray]:
    """The trivial choices: always single, always dual, and single exactly when the goal placement is the initial one."""
    same = features[:, FEATURES.index("same_placement")] > 0.5
    n = len(features)
    return {"always single": np.zeros(n, int), "always dual": np.ones(n, int),
            "single if same placement": np.where(same, 0, 1)}


class ArmCountPredictor:
    """The network with its feature standardisation; trained by ``fit``, saved and loaded with its versions."""

    def __init__(self, hidden: int = 64, mean=None, std=None, seed: int = 0):
        torch = _torch()
        self.hidden = hidden
        with torch.random.fork_rng(devices=[]):  # seeded weights; the caller's torch RNG is left as it was
            torch.manual_seed(seed)
            self.net = _network(len(FEATURES), hidden).double()
        self.mean = np.zeros(len(FEATURES)) if mean is None else np.asarray(mean, float)
        self.std = np.ones(len(FEATURES)) if std is None else np.asarray(std, float)
        self._objects: dict = {}  # per object: its feature context

    # -- learning --------------------------------------------------------------------------
    def fit(self, features: np.ndarray, out, epochs: int = 100, lr: float = 3e-3,
            weight_decay: float = 1e-4) -> list[float]:
        """Train on features (N, F) and both modes' outcomes (``Outcomes``, or ``SeededOutcomes`` of several
        planner seeds, whose success rates and ties are learned as such); the loss per epoch (full batch, Adam)."""
        torch = _torch()
        labels = out.labels()
        # A feature constant over the training tasks says nothing: it is centred, not scaled (scaled by its
        # zero spread, any other value on an unseen object would be enormous).
        std = features.std(axis=0)
        self.mean, self.std = features.mean(axis=0), np.where(std > 1e-6, std, 1.0)
        x = torch.tensor((features - self.mean) / self.std)
        y = torch.tensor(labels.success)
        t = torch.tensor(np.log1p(np.nan_to_num(labels.time)))
        both = torch.tensor(labels.race)
        faster = torch.tensor(labels.dual_faster)
        opt = torch.optim.Adam(self.net.parameters(), lr=lr, weight_decay=weight_decay)
        bce = torch.nn.BCEWithLogitsLoss()
        losses = []
        for _ in range(epochs):
            opt.zero_grad()
            z = self.net(x)
            # Time is learned only where the mode succeeded (a failure has no robot time).
            seen = (y > 0).double()
            time_loss = (((z[:, 2:4] - t) ** 2) * seen).sum() / seen.sum().clamp(min=1)
            # Which mode is faster, learned where both succeed: the choice then turns on it.
            race = (torch.nn.functional.binary_cross_entropy_with_logits(z[:, 4], faster, reduction="none")
                    * both).sum() / both.sum().clamp(min=1)
            loss = bce(z[:, :2], y) + 0.1 * time_loss + race
            loss.backward()
            opt.step()
            losses.append(float(loss.detach()))
        return losses

    # -- inference -------------------------------------------------------------------------
    def predict_features(self, features: np.ndarray) -> dict[str, np.ndarray]:
        """Per task (N, F): the success probability and robot time (s) of each mode, and the choice (0 single, 1 dual)."""
        torch = _torch()
        with torch.no_grad():
            z = self.net(torch.tensor((np.atleast_2d(features) - self.mean) / self.std)).numpy()
        p = 1.0 / (1.0 + np.exp(-z[:, [0, 1, 4]]))
        time = np.expm1(z[:, 2:4])
        both = (p[:, :2] >= 0.5).all(axis=1)
        choice = np.where(both, (p[:, 2] > 0.5).astype(int), (p[:, 1] > p[:, 0]).astype(int))
        return {"p_single": p[:, 0], "p_dual": p[:, 1], "p_dual_faster": p[:, 2], "time_single": time[:, 0],
                "time_dual": time[:, 1], "choice": choice}

    def predict(self, obj, init: int, goal: int, init_yaw: float = 0.0, goal_yaw: float = 0.0) -> dict:
        """Single or dual arm for an object (name, mesh path, ObjectModel or PreparedObject) from placement init
        to goal (yaws in rad).

        Returns {"choice": "single"|"dual", "p_single", "p_dual", "p_dual_faster", "time_single", "time_dual"}
        (times in s).
        """
        ctx = self.context(obj)
        n = len(ctx.prepared.placements)
        for k in (init, goal):
            if not 0 <= k < n:
                raise ValueError(f"placement {k} does not exist: the object has {n} (0..{n - 1})")
        f = task_features(ctx, init, goal, init_yaw, goal_yaw)
        r = self.predict_features(f[None])
        return {"choice": MODES[int(r["choice"][0])], **{k: float(v[0]) for k, v in r.items() if k != "choice"}}

    def context(self, obj):
        """An object's feature context (prepared model, hand-over set, reach tables), kept for the next tasks on it
        (all come from the disk cache after the first time)."""
        from planners.objects import ObjectModel, load_object
        from planners.prepare import PreparedObject, prepare_object

        # Keyed by what the object is (its mesh digest, and a prepared one's own grasps), not by
        # id(): ids are reused once freed.
        if isinstance(obj, PreparedObject):
            key = obj.object.digest + hashlib.sha256(obj.grasps.poses.tobytes()).hexdigest()
        else:
            key = obj.digest if isinstance(obj, ObjectModel) else str(obj)
        if key not in self._objects:
            if len(self._objects) > 32:
                self._objects.clear()
            prepared = obj if isinstance(obj, PreparedObject) else prepare_object(
                obj if isinstance(obj, ObjectModel) else load_object(obj))
            self._objects[key] = object_context(prepared)
        return self._objects[key]

    # -- storage ---------------------------------------------------------------------------
    def save(self, path) -> None:
        """Write the weights with the feature names and versions they need."""
        torch = _torch()
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        torch.save({"model_version": MODEL_VERSION, "feature_version": FEATURE_VERSION, "features": list(FEATURES),
                    "hidden": self.hidden, "mean": self.mean.tolist(), "std": self.std.tolist(),
                    "state": self.net.state_dict()}, path)

    @classmethod
    def load(cls, path=SHIPPED) -> ArmCountPredictor:
        """A saved predictor; refuses one made for other features or another model version."""
        torch = _torch()
        path = Path(path)
        if not path.exists():
            raise FileNotFoundError(f"no arm-count model at {path}")
        try:
            blob = torch.load(path, map_location="cpu", weights_only=True)
        except Exception as e:  # noqa: BLE001 - torch raises many kinds on a file that is not its own
            raise ValueError(f"{path} is not an arm-count model ({type(e).__name__})") from None
        if not isinstance(blob, dict) or not {"hidden", "mean", "std", "state"} <= set(blob):
            raise ValueError(f"{path} is not an arm-count model (train one with train/train_arm_count.py)")
        if blob.get("feature_version") != FEATURE_VERSION or blob.get("features") != list(FEATURES):
            raise ValueError(f"{path} was trained on features of version {blob.get('feature_version')}; this code "
                             f"computes version {FEATURE_VERSION}: train it again (train/train_arm_count.py)")
        if blob.get("model_version") != MODEL_VERSION:
            raise ValueError(f"{path} is a model of version {blob.get('model_version')}, this code reads "
                             f"version {MODEL_VERSION}")
        model = cls(hidden=int(blob["hidden"]), mean=blob["mean"], std=blob["std"])
        model.net.load_state_dict(blob["state"])
        model.net.eval()
        return model
