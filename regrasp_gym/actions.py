"""The environments' primitive actions: one Discrete space, and the decoder from index to primitive.

Index ranges, in order:

- ``pick(arm, grasp)``: arm-major, one block of ``n_grasps`` per arm of the environment;
- ``place(placement, yaw_bin)``: placement-major, ``yaw_bins + 1`` per placement; bin
  b < yaw_bins turns the object to the yaw ``2 pi b / yaw_bins`` at the work spot, and the
  last bin (``yaw_bins``) to the goal's yaw, so the goal placement's last bin is exactly the
  goal pose;
- dual arm only: ``present(handover)``, one per hand-over configuration, then
  ``receive(grasp)``, one per grasp (the free hand takes the object with that grasp).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Primitive:
    """A decoded action. Fields that do not apply to its kind are -1 (or '' for the arm)."""

    kind: str  # 'pick', 'place', 'present' or 'receive'
    arm: str = ""
    grasp: int = -1
    placement: int = -1
    yaw_bin: int = -1
    handover: int = -1

    def __str__(self) -> str:
        if self.kind == "pick":
            return f"pick({self.arm}, grasp {self.grasp})"
        if self.kind == "place":
            return f"place(placement {self.placement}, yaw bin {self.yaw_bin})"  # the last bin: the goal yaw
        if self.kind == "present":
            return f"present(hand-over {self.handover})"
        return f"receive(grasp {self.grasp})"


@dataclass(frozen=True)
class ActionSet:
    """The sizes that fix the action space, and the index arithmetic."""

    arms: tuple
    n_grasps: int
    n_placements: int
    yaw_bins: int
    n_handovers: int = 0  # 0: no present/receive (single arm)

    @property
    def _starts(self) -> dict:
        pick = 0
        place = pick + len(self.arms) * self.n_grasps
        present = place + self.n_placements * (self.yaw_bins + 1)
        receive = present + self.n_handovers
        end = receive + (self.n_grasps if self.n_handovers else 0)
        return {"pick": pick, "place": place, "present": present, "receive": receive, "end": end}

    @property
    def n(self) -> int:
        """The number of actions."""
        return self._starts["end"]

    def start(self, kind: str) -> int:
        """First index of a kind's block."""
        return self._starts[kind]

    def decode(self, a: int) -> Primitive:
        """The primitive of action index a; raises ValueError outside 0..n-1."""
        s = self._starts
        a = int(a)
        if not 0 <= a < s["end"]:
            raise ValueError(f"action {a} is outside 0..{s['end'] - 1}")
        if a < s["place"]:
            arm, g = divmod(a - s["pick"], self.n_grasps)
            return Primitive("pick", arm=self.arms[arm], grasp=g)
        if a < s["present"]:
            p, b = divmod(a - s["place"], self.yaw_bins + 1)
            return Primitive("place", placement=p, yaw_bin=b)
        if a < s["receive"]:
            return Primitive("present", handover=a - s["present"])
        return Primitive("receive", grasp=a - s["receive"])

    def encode(self, p: Primitive) -> int:
        """The action index of a primitive."""
        s = self._starts
        if p.kind == "pick":
            return s["pick"] + self.arms.index(p.arm) * self.n_grasps + p.grasp
        if p.kind == "place":
            return s["place"] + p.placement * (self.yaw_bins + 1) + p.yaw_bin
        if p.kind == "present" and self.n_handovers:
            return s["present"] + p.handover
        if p.kind == "receive" and self.n_handovers:
            return s["receive"] + p.grasp
        raise ValueError(f"{p} is not an action of this environment")
