"""The motion primitives as functions: a state in, a step and the next state out, or a failure; the scene left clean."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from planners import primitives
from planners.graph import Site
from planners.primitives import Failure, Motion
from planners.regrasp import SingleArmPlanner
from planners.tasks import WORK_SPOT, Task


def test_pick_then_place_return_new_states_and_leave_the_given_ones(prepared):
    planner = SingleArmPlanner(prepared["box_part"])
    start, goal = planner.end_sites(Task(1, 1, 0.0, 0.5), np.random.default_rng(0))
    grasp = int(np.intersect1d(start.grasps["right"], goal.grasps["right"])[0])
    scene, params, rng = planner.scene, planner.params.primitives, np.random.default_rng(1)
    state = planner.start_state()
    before = state.copy()
    picked = primitives.pick(scene, state, "right", start, grasp, rng, params)
    assert isinstance(picked, Motion)
    np.testing.assert_array_equal(state.q, before.q)  # the state passed in is not changed
    assert state.holder is None and picked.state.holder == "right"
    cols = planner.robot.columns("right")
    np.testing.assert_array_equal(picked.state.q[cols], picked.step.trajectory[-1])
    assert picked.state.jaw[0] == scene.jaw(grasp) and picked.step.placement == 1 and picked.step.handover == -1
    placed = primitives.place(scene, picked.state, "right", goal, grasp, rng, params)
    assert isinstance(placed, Motion) and placed.state.holder is None
    assert placed.state.jaw[0] == scene.opening(grasp) and placed.step.yaw == 0.5
    assert scene.model.attached == []  # nothing is left hanging from a hand


def test_a_primitive_that_cannot_be_done_says_why_and_leaves_the_scene_clean(prepared):
    planner = SingleArmPlanner(prepared["box_part"])
    start, _ = planner.end_sites(Task(1, 1), np.random.default_rng(0))
    grasp = int(start.grasps["right"][0])
    i = start.slot("right", grasp)
    # A site whose pre-grasp is the home pose: the straight approach from there to the grasp
    # leaves the line the TCP must follow.
    bad = Site(start.T, True, placement=1)
    home = planner.robot.description.arm("right").home
    bad.add("right", [grasp], start.q_grasp["right"][i:i + 1], home[None], start.q_lift["right"][i:i + 1])
    state = planner.start_state()
    out = primitives.pick(planner.scene, state, "right", bad, grasp, np.random.default_rng(0), planner.params.primitives)
    assert isinstance(out, Failure) and out.reason in ("ik", "collision")
    assert planner.scene.model.attached == []


def _rejected_picks(planner, state, params):
    """(site index, grasp) pairs whose picks pick_clear rejects, over the planner's intermediate sites."""
    sites = planner.intermediate_sites(WORK_SPOT)
    bad = []
    for n, site in enumerate(sites):
        g = site.grasps["right"]
        if len(g):
            clear = primitives.pick_clear(planner.scene, state, "right", site, g, params)
            bad += [(n, int(x)) for x in g[~clear]]
    return sites, bad


def test_the_fixed_end_checks_reject_only_primitives_that_fail(prepared):
    # The L block lying on its side at some yaws offers grasps whose wrist passes within the
    # approach's clearance of the table: IK and the site's own checks pass, the pick cannot.
    planner = SingleArmPlanner(prepared["l_block"])
    state, params = planner.start_state(), planner.params.primitives
    jump = replace(params, transit="jump")
    sites, bad = _rejected_picks(planner, state, params)
    assert len(bad) >= 20  # 114 of the 2,965 grasps the sites offer
    for n, g in bad[::max(1, len(bad) // 12)]:
        for p in (params, jump):
            out = primitives.pick(planner.scene, state, "right", sites[n], g, np.random.default_rng(0), p)
            assert isinstance(out, Failure) and out.reason == "collision", (n, g, p.transit)
    # A place of the same grasp at a rejected site fails too, from a hand that picked it elsewhere.
    checked = 0
    for n, g in bad:
        elsewhere = [m for m, s in enumerate(sites) if m != n and g in s.grasps["right"]
                     and primitives.pick_clear(planner.scene, state, "right", s, [g], params)[0]]
        picked = next((out for m in elsewhere for out in
                       [primitives.pick(planner.scene, state, "right", sites[m], g, np.random.default_rng(0), jump)]
                       if isinstance(out, Motion)), None)
        if picked is None:
            continue
        assert not primitives.place_clear(planner.scene, picked.state, "right", [sites[n]], g, params)[0]
        out = primitives.place(planner.scene, picked.state, "right", sites[n], g, np.random.default_rng(0), jump)
        assert isinstance(out, Failure) and out.reason == "collision"
        checked += 1
        if checked == 2:
            break
    assert checked == 2
    assert planner.scene.model.attached == []


def test_the_fixed_end_checks_pass_a_pick_that_works_and_refuse_grasps_the_site_lacks(prepared):
    planner = SingleArmPlanner(prepared["box_part"])
    start, goal = planner.end_sites(Task(1, 1, 0.0, 0.5), np.random.default_rng(0))
    grasp = int(np.intersect1d(start.grasps["right"], goal.grasps["right"])[0])
    state, params = planner.start_state(), planner.params.primitives
    assert primitives.pick_clear(planner.scene, state, "right", start, [grasp], params).tolist() == [True]
    picked = primitives.pick(planner.scene, state, "right", start, grasp, np.random.default_rng(1), params)
    assert primitives.place_clear(planner.scene, picked.state, "right", [goal], grasp, params).tolist() == [True]
    assert primitives.place_clear(planner.scene, picked.state, "right", [], grasp, params).shape == (0,)
    missing = int(np.setdiff1d(np.arange(len(prepared["box_part"].grasps)), start.grasps["right"])[0])
    with pytest.raises(ValueError, match="does not reach"):
        primitives.pick_clear(planner.scene, state, "right", start, [grasp, missing], params)


def test_the_hand_over_checks_reject_only_presents_and_receives_that_fail(prepared, handovers):
    from planners.registry import make_planner

    planner = make_planner("dual", prepared["box_part"])
    scene, params, hs = planner.scene, planner.params.primitives, planner.handovers
    jump = replace(params, transit="jump")
    state = planner.start_state()
    table = planner.table_sites(("right",), [(0, 0.0)], np.random.default_rng(0), WORK_SPOT)[0]
    seen = {"present": 0, "backoff": 0, "receive": 0, "accepted": 0}
    for g in map(int, table.grasps["right"]):
        if min(seen.values()) >= 2:
            break
        picked = primitives.pick(scene, state, "right", table, g, np.random.default_rng(0), jump)
        if not isinstance(picked, Motion):
            continue
        rows = np.flatnonzero((hs.arm == 0) & (hs.grasp == g))
        for r, clear in zip(rows, primitives.present_clear(scene, picked.state, "right", hs.q[rows], g)):
            air = planner.handover_site(int(hs.rotation[r]))
            shown = primitives.present(scene, picked.state, "right", air, g, np.random.default_rng(0), jump)
            if not clear:
                assert isinstance(shown, Failure) and shown.reason == "collision"
                seen["present"] += 1
            if not isinstance(shown, Motion):
                continue
            site = planner.with_pairs(air.restrict({"right": [g], "left": air.grasps["left"]}))
            free = site.grasps["left"][~site.blocked[0]]
            back = primitives.backoff_reachable(scene, "right", site, g)
            ok = primitives.receive_clear(scene, shown.state, "left", site, free, g, params)
            picks = np.flatnonzero(~ok)[:2] if back else np.arange(min(2, len(free)))
            for i in picks:
                out = primitives.receive(scene, shown.state, "left", g, site, int(free[i]), np.random.default_rng(0),
                                         jump)
                assert isinstance(out, Failure) and out.reason == ("collision" if back else "ik")
                seen["receive" if back else "backoff"] += 1
            seen["accepted"] += int(back and ok.any())
    assert min(seen.values()) >= 2, seen
    assert scene.model.attached == []


def test_the_scene_keeps_a_straight_lines_ik_as_a_function_of_its_ends(prepared):
    planner = SingleArmPlanner(prepared["box_part"])
    start, _ = planner.end_sites(Task(1, 1), np.random.default_rng(0))
    scene = planner.scene
    q_pre, q_grasp = start.q_pre["right"][0], start.q_grasp["right"][0]
    first = primitives._line(scene, "right", q_pre, q_grasp)
    assert not isinstance(first, Failure) and not first.flags.writeable  # shared, so nobody may write to it
    assert primitives._line(scene, "right", q_pre.copy(), q_grasp.copy()) is first  # kept, by value
    # What is kept is what a fresh solve gives, and a path starting elsewhere is solved anew.
    np.testing.assert_array_equal(first, primitives._solve_line(scene, "right", q_pre, q_grasp))
    back = primitives._line(scene, "right", q_grasp, q_pre)
    assert back is not first and np.allclose(back[::-1][[0, -1]], first[[0, -1]])
    # The TCP follows the line: every waypoint lies on the segment between the ends.
    kin = scene.kin["right"]
    p = np.array([kin.fk(q)[:3, 3] for q in first])
    d = (p[-1] - p[0]) / np.linalg.norm(p[-1] - p[0])
    off = (p - p[0]) - ((p - p[0]) @ d)[:, None] * d
    assert np.abs(off).max() < 1e-4
