"""IK's compiled fast path against its numpy path, call by call: success, iterations and joint differences.

    python benchmarks/ik_agreement.py [N]    # N single reachable targets (default 10000), and the cases below

Each call is made twice, with the fast path on (``ArmKinematics.FAST_PATH_ROWS`` as shipped)
and off (0: numpy alone), on the same targets and the same seeded ``rng``: single targets,
reachable, perturbed and 3 m away; small and medium batches with some unreachable rows;
straight lines seeded on the joint line as the planners' segments are; q0 = home; a turned
waist; the waist free; the left arm through the mirrored chain, alone and in mixed batches.
"""
import sys
import time

import numpy as np
from planners.kinematics import ArmKinematics, RobotModel, mirror_configuration

robot = RobotModel()
stats = {}

SHIPPED = ArmKinematics.FAST_PATH_ROWS


def run(name, fn):
    """Call fn with the fast path, then without; add the differences to the case's tally."""
    ArmKinematics.FAST_PATH_ROWS = SHIPPED
    a = fn()
    ArmKinematics.FAST_PATH_ROWS = 0
    b = fn()
    ArmKinematics.FAST_PATH_ROWS = SHIPPED
    s = stats.setdefault(name, dict(targets=0, calls=0, succ_diff=0, it_diff=0, maxdq=0.0, ident=0, maxpe=0.0, success=0))
    s["calls"] += 1
    s["targets"] += np.size(a.success)
    s["succ_diff"] += int(np.sum(np.asarray(a.success) != np.asarray(b.success)))
    s["it_diff"] += int(a.iterations != b.iterations)
    d = np.abs(np.atleast_2d(a.q) - np.atleast_2d(b.q)).max(axis=1)
    ok = np.atleast_1d(a.success)
    s["maxdq"] = max(s["maxdq"], float(d[ok].max(initial=0)))
    s["maxdq_fail"] = max(s.get("maxdq_fail", 0.0), float(d[~ok].max(initial=0)))
    s["maxpe"] = max(s["maxpe"], float(np.abs(a.position_error - b.position_error).max()))
    s["ident"] += int(np.array_equal(a.q, b.q))
    s["success"] += int(np.sum(a.success))

N = int(sys.argv[1]) if len(sys.argv) > 1 else 10000
rng = np.random.default_rng(123)
kin = robot.arm("right")
q = kin.random_configurations(rng, N)
T = kin.fk(q)
t0 = time.time()
for i in range(N):  # single targets, default options
    run("single reachable", lambda: kin.ik(T[i], np.random.default_rng(i)))
far = T[: N // 10].copy()
far[:, :3, 3] += rng.normal(size=(len(far), 3)) * 0.5
for i in range(len(far)):
    run("single perturbed/unreachable", lambda: kin.ik(far[i], np.random.default_rng(i)))
far3 = T[:200].copy(); far3[:, 0, 3] += 3.0
for i in range(len(far3)):
    run("single 3 m away", lambda: kin.ik(far3[i], np.random.default_rng(i)))
# small mixed batches with some unreachable rows
k = 0
for i in range(300):
    n = int(rng.integers(2, 40))
    idx = rng.integers(0, N, n)
    Tb = T[idx].copy()
    bad = rng.random(n) < 0.2
    Tb[bad, :3, 3] += rng.normal(size=(bad.sum(), 3))
    run("batches 2-39 with 20% perturbed", lambda: kin.ik(Tb, np.random.default_rng(i)))
for i in range(12):  # medium batches: rounds of 100-2000 rows (numpy: LAPACK below 600 rows, Cholesky above)
    n = [60, 150, 400, 1000][i % 4]
    idx = rng.integers(0, N, n)
    Tb = T[idx].copy()
    bad = rng.random(n) < 0.1
    Tb[bad, :3, 3] += rng.normal(size=(bad.sum(), 3))
    run("batches 60-1000 with 10% perturbed", lambda: kin.ik(Tb, np.random.default_rng(i)))
# _straight style: q0 on the joint line, one round
for i in range(300):
    qa, qb = q[2 * i], q[2 * i + 1]
    qb = qa + np.clip(qb - qa, -0.3, 0.3)
    qb = np.clip(qb, kin.lower, kin.upper)
    a, b = kin.fk(qa), kin.fk(qb)
    n = max(2, int(np.ceil(np.linalg.norm(b[:3, 3] - a[:3, 3]) / 0.01)) + 1)
    n = min(n, 40)
    t = np.linspace(0, 1, n)
    tg = np.repeat(b[None], n, axis=0); tg[:, :3, 3] = a[:3, 3] + t[:, None] * (b[:3, 3] - a[:3, 3])
    seeds = qa + t[:, None] * (qb - qa)
    run("straight-line q0 seeds, one round", lambda: kin.ik(tg, np.random.default_rng(0), q0=seeds, seeds_per_round=(1,)))
# q0 seeded, default rounds
for i in range(500):
    run("single q0 = home, default rounds", lambda: kin.ik(T[i], np.random.default_rng(i), q0=robot.home[robot.columns("right")]))
# turned waist
w = rng.uniform(-1, 1, 500)
Tw = kin.fk(q[:500], waist=w)
for i in range(500):
    run("single turned waist", lambda: kin.ik(Tw[i], np.random.default_rng(i), waist=w[i]))
# waist free
free = robot.arm("right", waist_free=True)
for i in range(500):
    run("single waist free", lambda: free.ik(Tw[i], np.random.default_rng(i)))
# left arm through RobotModel.ik (mirrored onto the right chain)
left = robot.arm("left")
ql = mirror_configuration(kin.random_configurations(rng, 500))
Tl = left.fk(ql)
for i in range(500):
    run("left arm via RobotModel.ik", lambda: robot.ik(np.array(["left"]), Tl[i:i + 1], np.random.default_rng(i)))
for i in range(100):
    arms = np.array(["left", "right"] * 5)
    tg = np.concatenate([Tl[5 * i:5 * i + 5], T[5 * i:5 * i + 5]])[[0, 5, 1, 6, 2, 7, 3, 8, 4, 9]]
    run("mixed arms batch of 10", lambda: robot.ik(arms, tg, np.random.default_rng(i), q0=np.zeros(6)))
print(f"{time.time() - t0:.0f} s")
tot = dict(targets=0, succ_diff=0, it_diff=0, calls=0, ident=0)
print("| case | calls | targets | solved | success differs | iterations differ | q bit-identical calls | max abs q diff, solved (rad) | max abs q diff, failed (rad) | max pos-error diff (m) |")
print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
for name, s in stats.items():
    print(f"| {name} | {s['calls']} | {s['targets']} | {s['success']} | {s['succ_diff']} | {s['it_diff']} | {s['ident']} | {s['maxdq']:.1e} | {s['maxdq_fail']:.1e} | {s['maxpe']:.1e} |")
    for k in tot: tot[k] += s[k]
print("total", tot)
