"""The ``regrasp`` command line: the top layer, over the planners, the environments and the agents."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from planners import __version__
from planners.objects import MAX_FACES
from planners.description import ARMS
from planners.registry import PLANNERS

from . import arguments as arg

VIDEO_SUFFIXES = (".mp4", ".gif", ".webm", ".mkv", ".avi", ".mov")  # what imageio writes, through ffmpeg or pillow


def _demo(args: argparse.Namespace) -> int:
    """Run one expert episode in an environment; show it in the GUI or write a video."""
    import gymnasium as gym

    import regrasp_gym  # noqa: F401
    from .experts import EXPERTS, check_expert, rollout

    expert = args.expert or ("single" if args.env.startswith("Single") else "mixed")
    try:
        check_expert(args.env, expert)
    except ValueError as e:
        return _fail("demo", str(e))
    frames: list = []
    if args.video:
        try:
            import imageio.v2 as imageio
        except ImportError:
            print("regrasp demo: --video needs imageio (pip install 'regrasp-gym[video]')", file=sys.stderr)
            return 2
        try:
            arg.check_output_file(args.video, VIDEO_SUFFIXES)
        except ValueError as e:
            return _fail("demo", str(e))
    render_mode = "human" if args.gui else ("rgb_array" if args.video else None)
    size = {"camera_width": args.size[0], "camera_height": args.size[1]} if args.video else {}
    env = gym.make(args.env, object=args.object, scale=args.scale, render_mode=render_mode, **size)
    try:
        if args.video:
            env.unwrapped.record_frames(frames.append, args.fps, args.speedup)
        policy = EXPERTS[expert](env, seed=args.seed)
        record = rollout(env, policy, 1, seed=args.seed)[0]
        steps = [s.describe() for s in policy.last_plan.steps] if policy.last_plan is not None else []
        if args.video and frames:
            # A GIF's frame time is in whole hundredths of a second; imageio takes it in seconds (duration).
            kw = {"duration": 1.0 / args.fps, "loop": 0} if args.video.lower().endswith(".gif") else {"fps": args.fps}
            imageio.mimsave(args.video, frames, **kw)
    finally:
        env.close()
    if args.video and frames and not (Path(args.video).is_file() and Path(args.video).stat().st_size):
        # imageio's ffmpeg writer reports a file it could not open on stderr without raising.
        return _fail("demo", f"the video {args.video} was not written")
    out = {**record, "expert": expert, "env": args.env, "object": args.object, "plan": steps}
    if args.video:
        out["video"] = args.video
        out["frames"] = len(frames)
    if args.json:
        print(json.dumps(out, indent=2, default=float))
        return 0
    t = env.unwrapped.task
    print(f"{args.env} with {args.object}: placement {t['init_placement']} at {np.degrees(t['init_yaw']):.0f} deg "
          f"-> placement {t['goal_placement']} at {np.degrees(t['goal_yaw']):.0f} deg; {expert} expert")
    for s in steps:
        print(f"  {s}")
    print(f"  {'success' if record['success'] else 'failed'} in {record['steps']} steps; planning "
          f"{record['planning_time']:.2f} s, robot time {record['execution_time']:.1f} s, "
          f"{record['arms_used']} arm(s)" + (f"; video: {args.video} ({len(frames)} frames)" if args.video else ""))
    return 0 if record["success"] else 1


def _info(args: argparse.Namespace) -> int:
    """Describe an object: size, facets, grasps, placements (planned or from the cache)."""
    from planners.facets import cluster_facets
    from planners.grasps import GraspParams
    from planners.objects import load_object
    from planners.kinematics import shared_robot
    from planners.prepare import prepare_object

    obj = load_object(args.object, scale=args.scale, max_faces=args.max_faces)
    t = time.perf_counter()
    prep = prepare_object(obj)
    seconds = time.perf_counter() - t
    facets = cluster_facets(obj.mesh, GraspParams().facet_tolerance)
    report = {
        "object": obj.name,
        "extents_m": obj.extents.round(6).tolist(),
        "volume_m3": round(obj.volume, 12),
        "center_of_mass_m": obj.center_mass.round(6).tolist(),
        "triangles": int(len(obj.mesh.faces)),
        "facets": int(len(facets.faces)),
        "convex_pieces": len(obj.pieces),
        "repairs": list(obj.repairs),
        "grasps": int(len(prep.grasps)),
        "contact_pairs": int(len(np.unique(prep.grasps.pair))),
        "placements": [{"index": k, "stability": round(float(s), 4),
                        "standing_normal": prep.placements.normals[k].round(4).tolist(),
                        "grasps": int(len(prep.placements.grasps[k]))}
                       for k, s in enumerate(prep.placements.stability)],
        "from_cache": prep.loaded,
        "seconds": round(seconds, 3),
    }
    # The description is printed either way; an object that cannot rest on the table is still an error.
    unusable = (0 if len(prep.placements) else
                _fail("info", f"{obj.name} has no stable placement on the table: it cannot be used for tasks"))
    if args.json:
        print(json.dumps(report, indent=2))
        return unusable
    x, y, z = report["extents_m"]
    print(f"{obj.name}: {x:.4f} x {y:.4f} x {z:.4f} m, volume {obj.volume * 1e6:.2f} cm^3, "
          f"{report['triangles']} triangles, {report['facets']} facets, {report['convex_pieces']} convex pieces")
    if obj.repairs:
        print(f"  repaired: {', '.join(obj.repairs)}")
    if not len(prep.grasps):
        stroke = shared_robot().gripper("right").stroke
        print(f"  no grasps: no pair of opposite faces fits the {stroke:.3f} m jaw with force closure")
    else:
        print(f"  {report['grasps']} grasps on {report['contact_pairs']} contact pairs")
    print(f"  {len(prep.placements)} stable placements ({'cached' if prep.loaded else 'planned'} in {seconds:.2f} s):")
    for p in report["placements"]:
        print(f"    [{p['index']}] stability {p['stability']:.3f}  standing on normal "
              f"{p['standing_normal']}  {p['grasps']} grasps")
    return unusable


def _plan(args: argparse.Namespace) -> int:
    """Plan a regrasp task for an object between two placements, optionally played back in pybullet."""
    from planners.objects import load_object
    from planners.prepare import prepare_object
    from planners.registry import make_planner
    from planners.tasks import Task

    prepared = prepare_object(load_object(args.object, scale=args.scale, max_faces=args.max_faces))
    n = len(prepared.placements)
    if not n:
        print(f"regrasp plan: {prepared.object.name} has no stable placement on the table: no task can be set",
              file=sys.stderr)
        return 2
    for which, k in (("--init", args.init), ("--goal", args.goal)):
        if not 0 <= k < n:
            print(f"regrasp plan: {which} {k}: {args.object} has {n} placements (0..{n - 1}); "
                  f"see 'regrasp info {args.object}'", file=sys.stderr)
            return 2
    task = Task(args.init, args.goal, np.radians(args.init_yaw), np.radians(args.goal_yaw))
    planner = make_planner(args.planner, prepared, arm=args.arm)
    plan = planner.plan(task, np.random.default_rng(args.seed))
    out = plan.summary()
    if args.validate and plan.success:
        from regrasp_gym.playback import validate

        report = validate(prepared, task, plan, gui=args.gui)
        out["validation"] = {"at_goal": bool(report.at_goal()), "verdict": report.failure or "success", "position_error_m": round(report.position_error, 5),
                             "rotation_error_deg": round(float(np.degrees(report.rotation_error)), 3),
                             "unintended_contacts": len(report.contacts)}
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        head = "plan found" if plan.success else f"no plan: {plan.failure}"
        print(f"{args.object}, placement {args.init} -> {args.goal}: {head}")
        for s in out["steps"]:
            print(f"  {s}")
        times = ", ".join(f"{k} {v:.3f} s" for k, v in out["planning_time_s"].items())
        print(f"  planning: {times}; {plan.researches} re-searches; execution {plan.execution_time:.1f} s")
        if "validation" in out:
            v = out["validation"]
            print(f"  pybullet: {'at the goal' if v['at_goal'] else 'NOT at the goal'} "
                  f"({v['position_error_m'] * 1000:.1f} mm, {v['rotation_error_deg']:.2f} deg), "
                  f"{v['unintended_contacts']} unintended contacts")
    return 0 if plan.success else 1


def _prepare(args: argparse.Namespace) -> int:
    """Fill the disk cache for objects ahead of time: grasps, placements, hand-over tables and reach tables."""
    from planners.objects import load_object
    from planners.prepare import prepare_object
    from planners.registry import make_planner
    from planners.tasks import WORK_SPOT

    for name in args.objects:
        t = time.perf_counter()
        prepared = prepare_object(load_object(name, scale=args.scale, max_faces=args.max_faces))
        if not len(prepared.placements):
            return _fail("prepare", f"{prepared.object.name} has no stable placement on the table: it cannot be used "
                                    "for tasks")
        mixed = make_planner("mixed", prepared)  # both arms' reach at the intermediate poses, and the hand-over set
        mixed.intermediate_sites(WORK_SPOT)
        hs = mixed.handovers
        print(f"{prepared.object.name}: {len(prepared.grasps)} grasps, {len(prepared.placements)} placements, "
              f"{len(hs.grasp):,} reachable hand-over entries; "
              f"{'all from the cache' if prepared.loaded and hs.loaded else 'cache filled'} in "
              f"{time.perf_counter() - t:.1f} s")
    return 0


def _handover_map(args: argparse.Namespace) -> int:
    """Compute (or load) the hand-over position map, print the chosen position, optionally draw it."""
    from planners.handover import HandoverParams, handover_map

    params = HandoverParams(min_manipulability=args.threshold)
    if args.out:
        try:
            arg.check_output_file(args.out, arg.figure_suffixes())
        except ImportError:
            return _fail("handover-map", "--out needs matplotlib, a dependency of regrasp-gym (pip install matplotlib)")
    t = time.perf_counter()
    hmap = handover_map(params=params)
    seconds = time.perf_counter() - t
    nx, nz = hmap.shape
    count = hmap.approachability.reshape(nx, nz)
    report = {"position_m": hmap.position.round(4).tolist(), "approachability": int(count.max()),
              "rotations_per_point": int(hmap.manipulability.shape[1] * hmap.manipulability.shape[2]),
              "grid_points": int(nx * nz), "threshold": params.min_manipulability, "seconds": round(seconds, 3)}
    if args.out:
        _draw_handover_map(hmap, args.out)
        report["figure"] = args.out
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    x, y, z = report["position_m"]
    print(f"hand-over position: ({x:.3f}, {y:.3f}, {z:.3f}) m, world frame; approachability "
          f"{report['approachability']} of {report['rotations_per_point']} (arm, rotation) pairs "
          f"over {report['grid_points']} grid points ({seconds:.2f} s)")
    if args.out:
        print(f"map written to {args.out}")
    return 0


def _draw_handover_map(hmap, out: str) -> None:
    """Two panels over the grid (x, z): mean manipulability of the approaching rotations, and approachability."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    nx, nz = hmap.shape
    xs, zs = hmap.points[:, 0].reshape(nx, nz)[:, 0], hmap.points[:, 2].reshape(nx, nz)[0]
    good = hmap.approachable
    mean = np.where(good.any(axis=(1, 2)), (hmap.manipulability * good).sum(axis=(1, 2)) / np.maximum(good.sum(axis=(1, 2)), 1), 0)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.5), constrained_layout=True)
    step = xs[1] - xs[0] if nx > 1 else 0.05
    extent = [xs[0] - step / 2, xs[-1] + step / 2, zs[0] - step / 2, zs[-1] + step / 2]
    for ax, values, title in ((axes[0], mean.reshape(nx, nz), "mean manipulability of approaching rotations"),
                              (axes[1], hmap.approachability.reshape(nx, nz), "approachability (arm, rotation) pairs")):
        im = ax.imshow(values.T, origin="lower", extent=extent, cmap="viridis", aspect="equal")
        fig.colorbar(im, ax=ax, shrink=0.8)
        bx, _, bz = hmap.position
        ax.plot([bx], [bz], marker="*", color="red", markersize=16, markeredgecolor="white")
        ax.set_xlabel("x (m, world)")
        ax.set_ylabel("z (m, world)")
        ax.set_title(title, fontsize=10)
    for (i, j), v in np.ndenumerate(hmap.approachability.reshape(nx, nz)):
        axes[1].text(xs[i], zs[j], str(v), ha="center", va="center", fontsize=6, color="white")
    fig.suptitle(f"Hand-over position on the plane y = 0: ({hmap.position[0]:.2f}, 0, {hmap.position[2]:.2f}) m")
    fig.savefig(out, dpi=120)
    plt.close(fig)


def _compare(args: argparse.Namespace) -> int:
    """Run (or resume) the paper's comparison experiment, then draw its figures and write its report."""
    from regrasp_gym.experiment import CompareConfig, read_config, run_compare
    from regrasp_gym.report import write_outputs

    trials = args.trials if args.trials is not None else (10 if args.quick else 100)
    try:
        config = CompareConfig(objects=tuple(args.objects), planners=tuple(args.planners), trials=trials,
                               seed=args.seed, placements=args.placements, max_placements=args.max_placements,
                               validate=not args.no_validate, scale=args.scale, planner_seeds=args.planner_seeds)
        log = run_compare(config, args.out, workers=args.workers, backend=args.backend,
                          progress=not args.no_progress, ray_address=args.ray_address)
        found = write_outputs(args.out)
    except (ValueError, RuntimeError, FileNotFoundError) as e:
        print(f"regrasp compare: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        try:
            kept = f"{read_config(Path(args.out))['rows']} rows"
        except (ValueError, KeyError):
            kept = "the finished rows"
        print(f"regrasp compare: interrupted; {kept} kept in {Path(args.out) / 'results.csv'}; "
              "run the same command again to resume", file=sys.stderr)
        return 130
    if args.json:
        cells = {name: {k: [[int(c[0]), int(c[1])] for c in f[k]] for k in ("better", "worse", "even")}
                 for name, f in found.items()}
        print(json.dumps({"out": str(args.out), "plans": log.plans, "done_before": log.skipped,
                          "wall_time_s": round(log.wall_time, 3), "dual_vs_single_cells": cells}, indent=2))
        return 0
    print(f"{log.plans} plans in {log.wall_time:.0f} s ({log.plans / max(log.wall_time, 1e-9):.1f} per second; "
          f"{log.skipped} done before); figures and report in {args.out}/")
    for name, f in found.items():
        print(f"  {name}: dual-arm better in {len(f['better'])} cells, worse in {len(f['worse'])}, "
              f"even in {len(f['even'])}")
    return 0


def _objects(args: argparse.Namespace) -> int:
    """Write a procedural family of objects as STL files (and their convex pieces as OBJ), or the CAD-like part."""
    from planners.family import KINDS, family, generate, write_family

    if args.cad_part:
        from planners.cad_part import drafted_box, write_cad_part

        path = write_cad_part(Path(args.out) / "cad_box.stl")
        mesh = drafted_box()
        print(f"{path}  a moulded open box, 5 degrees of draft, {len(mesh.faces):,} triangles, in millimetres: "
              f"load it with --scale 0.001")
        return 0

    try:
        objects = ([generate(k, args.seed + i) for i in range(args.family) for k in args.kinds]
                   if args.kinds else family(args.family, args.seed))
    except ValueError as e:
        print(f"regrasp objects: {e}", file=sys.stderr)
        return 2
    paths = write_family(objects, args.out)
    if args.json:
        print(json.dumps([{"name": o.name, "kind": o.kind, "path": str(p), "extents_m": o.mesh.extents.tolist(),
                           "volume_m3": float(o.mesh.volume), "pieces": len(o.pieces)}
                          for o, p in zip(objects, paths)], indent=2))
        return 0
    for o, p in zip(objects, paths):
        e = o.mesh.extents
        print(f"{p}  {o.kind:10s} {e[0]:.3f} x {e[1]:.3f} x {e[2]:.3f} m, {len(o.pieces)} convex pieces")
    print(f"{len(paths)} objects in {args.out}/ (kinds: {', '.join(KINDS)})")
    return 0


def _choose(args: argparse.Namespace) -> int:
    """Ask the learned arm-count predictor: single or dual arm for an object from one placement to another."""
    try:
        from .arm_count import SHIPPED, ArmCountPredictor

        from planners.objects import load_object

        if (args.init is None) != (args.goal is None):
            raise ValueError("give both --init and --goal for a task, or neither for the whole object")
        if args.init is not None and args.plot:
            raise ValueError("--plot draws a whole object's grid: leave out --init and --goal")
        if args.abstract_plans and args.init is None:
            raise ValueError("--abstract-plans decides one task: give --init and --goal")
        if args.plot:  # before the predictions, which take seconds
            arg.check_output_file(_figure_path(args.plot), arg.figure_suffixes())
        obj = load_object(args.object, scale=args.scale, max_faces=args.max_faces)
        if args.abstract_plans:  # no predictor: the planners alone
            return _choose_by_abstract_plans(args, obj)
        model = ArmCountPredictor.load(args.model or SHIPPED)
        if args.init is None:
            return _choose_object(args, model, obj)
        r = model.predict(obj, args.init, args.goal, np.radians(args.init_yaw), np.radians(args.goal_yaw))
    except (ValueError, RuntimeError, FileNotFoundError) as e:
        print(f"regrasp choose: {e}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(r, indent=2))
        return 0
    print(f"{args.object}, placement {args.init} -> {args.goal}: use {r['choice']} arm"
          f"{'s' if r['choice'] == 'dual' else ''} (success: single {100 * r['p_single']:.0f}%, dual "
          f"{100 * r['p_dual']:.0f}%; robot time: single {r['time_single']:.1f} s, dual {r['time_dual']:.1f} s; "
          f"dual the faster: {100 * r['p_dual_faster']:.0f}%)")
    return 0


def _choose_by_abstract_plans(args: argparse.Namespace, obj) -> int:
    """``regrasp choose --abstract-plans``: both modes' abstract plans of the task (agents/abstract_choice.py)."""
    from planners.prepare import prepare_object
    from planners.tasks import Task

    from .abstract_choice import MODES, abstract_choice, abstract_planners

    task = Task(args.init, args.goal, float(np.radians(args.init_yaw)), float(np.radians(args.goal_yaw)))
    choice, ok, t = abstract_choice(abstract_planners(prepare_object(obj)), task, np.random.default_rng(args.seed))
    r = {"object": args.object, "init": args.init, "goal": args.goal, "method": "abstract plans",
         "choice": MODES[choice],
         **{m: {"success": bool(ok[k]), "robot_time": float(t[k]) if ok[k] else None} for k, m in enumerate(MODES)}}
    if args.json:
        print(json.dumps(r, indent=2))
        return 0
    said = ", ".join(f"{m} {f'{t[k]:.1f} s' if ok[k] else 'no plan'}" for k, m in enumerate(MODES))
    print(f"{args.object}, placement {args.init} -> {args.goal}: use {r['choice']} arm"
          f"{'s' if r['choice'] == 'dual' else ''} (abstract plans' robot time: {said})")
    return 0


def _choose_object(args: argparse.Namespace, model, obj) -> int:
    """``regrasp choose OBJECT`` without a task: the predicted success rates over the object's placement grid."""
    from .object_choice import choice_figure, choose_object

    answer = choose_object(model, obj, trials=args.trials, seed=args.seed)
    answer["object"] = args.object
    if args.plot:
        figure = _figure_path(args.plot)
        written = choice_figure(answer, model.context(obj).prepared, figure.with_suffix(""), suffixes=(figure.suffix,))
        answer["figure"] = str(written[0])
    if args.json:
        print(json.dumps(answer, indent=2))
        return 0
    print(f"{args.object}: {answer['recommendation']} (predicted success over {len(answer['grid']['placements'])}"
          f" x {len(answer['grid']['placements'])} placement cells, {args.trials} yaws each: single "
          f"{100 * answer['single']['success_rate']:.0f}%, dual {100 * answer['dual']['success_rate']:.0f}%)"
          + (f"; figure in {answer['figure']}" if args.plot else ""))
    return 0


def _figure_path(text: str) -> Path:
    """A figure's file: the path given, as a PNG if it has no suffix."""
    path = Path(text)
    return path if path.suffix else path.with_suffix(".png")


def _export_minari(args: argparse.Namespace) -> int:
    """Write expert episodes as a Minari dataset (agents/minari_export.py); a bad pair or id is one line."""
    from .minari_export import DatasetExists, export_expert_dataset, require_minari

    try:
        require_minari()
    except ImportError as e:
        return _fail("export-minari", str(e))
    try:
        done = export_expert_dataset(args.env, args.object, args.expert, args.episodes, args.dataset_id,
                                     seed=args.seed, scale=args.scale, overwrite=args.overwrite,
                                     progress=not args.no_progress)
    except DatasetExists as e:
        return _fail("export-minari", f"a dataset {e.dataset_id} already exists ({e.path}): give a new "
                                      f"--dataset-id (say {e.suggestion}) or --overwrite")
    seeds = f"seeds {done.seeds[0]}..{done.seeds[-1]}" if done.episodes > 1 else f"seed {done.seeds[0]}"
    if args.json:
        print(json.dumps({"dataset_id": done.dataset_id, "path": str(done.path), "episodes": done.episodes,
                          "steps": done.steps, "successes": done.successes, "seeds": list(done.seeds),
                          "replaced": done.replaced, "env": args.env, "object": args.object,
                          "expert": args.expert}, indent=2))
        return 0
    print(f"{done.dataset_id}: {done.episodes} episode{'s' if done.episodes > 1 else ''} ({done.successes} "
          f"successful), {done.steps} steps of the {args.expert} expert on {args.env} with {args.object}, {seeds}"
          f"{'; replaced the old dataset' if done.replaced else ''}; in {done.path}")
    return 0


def _fail(command: str, message: str) -> int:
    """Say why a subcommand cannot go on, in one line on stderr; the exit code (2)."""
    print(f"regrasp {command}: {message}", file=sys.stderr)
    return 2


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr (and exit code 2), with where to look."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: {message} (see {self.prog} --help)\n")


def _task_arguments(p: argparse.ArgumentParser, required: bool = True) -> None:
    """An object and a task on it: placements (see 'regrasp info') and yaws in degrees."""
    p.add_argument("object", help="a built-in object or a mesh file")
    whole = "" if required else "; without --init and --goal, the whole object's placement grid"
    p.add_argument("--init", type=int, required=required, help=f"initial placement index (see 'regrasp info'){whole}")
    p.add_argument("--goal", type=int, required=required, help="goal placement index")
    p.add_argument("--init-yaw", type=arg.finite, default=0.0,
                   help="initial yaw about the vertical, in degrees (the Python API takes radians; default 0)")
    p.add_argument("--goal-yaw", type=arg.finite, default=0.0, help="goal yaw about the vertical, in degrees (default 0)")


def _mesh_arguments(p: argparse.ArgumentParser, faces: bool = True) -> None:
    """How a named mesh is read: its scale and, where the command loads it itself, the face limit."""
    p.add_argument("--scale", type=arg.positive, default=1.0,
                   help="multiply the mesh (default 1: metres; 0.001 for a mesh in millimetres)")
    if faces:
        p.add_argument("--max-faces", type=arg.count, default=MAX_FACES,
                       help=f"refuse meshes with more triangles (default {MAX_FACES:,})")


def _size(text: str) -> tuple[int, int]:
    """An image size WxH in pixels, each from 16 to 4096."""
    w, _, h = text.lower().partition("x")
    try:
        size = (int(w), int(h))
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be WIDTHxHEIGHT in pixels, such as 320x240; got {text!r}") from None
    if not all(16 <= v <= 4096 for v in size):
        raise argparse.ArgumentTypeError(f"each side must be 16 to 4096 pixels, got {text}")
    return size


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``regrasp`` and its subcommands."""
    parser = _Parser(
        prog="regrasp",
        description="Single-arm and dual-arm regrasp planning for a HiroNX robot in pybullet.",
        epilog="Units: lengths in metres (meshes too, unless --scale says otherwise), angles on the command line "
               "in degrees (radians in the Python API and in JSON output), times in seconds (robot time at the "
               "planned joint speeds).")
    parser.add_argument("--version", action="version", version=f"regrasp-gym {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    demo = sub.add_parser("demo", help="run an expert episode in an environment (GUI or video)")
    demo.add_argument("--env", default="DualArmRegrasp-v0", choices=["SingleArmRegrasp-v0", "DualArmRegrasp-v0"])
    demo.add_argument("--object", default="box_part", help="a built-in object or a mesh file")
    demo.add_argument("--expert", choices=PLANNERS,
                      help="default: single on the single-arm env, mixed on the dual-arm env")
    demo.add_argument("--seed", type=arg.seed, default=0)
    _mesh_arguments(demo, faces=False)
    demo.add_argument("--video", type=arg.output_path, help=f"write the episode to this video file ({', '.join(VIDEO_SUFFIXES)})")
    demo.add_argument("--fps", type=arg.positive, default=10.0, help="video frames per second (default 10)")
    demo.add_argument("--speedup", type=arg.positive, default=4.0,
                      help="video time against robot time at the planned joint speeds (default 4: 4x faster)")
    demo.add_argument("--size", type=_size, default=(320, 240), metavar="WxH", help="video size in pixels (default 320x240)")
    demo.add_argument("--json", action="store_true", help="print JSON")
    demo.add_argument("--gui", action="store_true", help="show it in the pybullet GUI")
    demo.set_defaults(func=_demo)
    info = sub.add_parser("info", help="an object's size, grasps and stable placements")
    info.add_argument("object", help="a built-in object (t_tube, l_block, box_part) or a mesh file")
    _mesh_arguments(info)
    info.add_argument("--json", action="store_true", help="print JSON")
    info.set_defaults(func=_info)
    plan = sub.add_parser("plan", help="plan a regrasp between two placements (see 'regrasp info')")
    _task_arguments(plan)
    plan.add_argument("--planner", choices=PLANNERS, default="single",
                      help="single-arm table regrasp, dual-arm hand-over, or both in one graph")
    plan.add_argument("--arm", choices=ARMS, default="right", help="the single-arm planner's arm")
    plan.add_argument("--seed", type=arg.seed, default=0)
    _mesh_arguments(plan)
    plan.add_argument("--validate", action="store_true", help="play the plan back in pybullet")
    plan.add_argument("--gui", action="store_true", help="with --validate: show it in the pybullet GUI")
    plan.add_argument("--json", action="store_true", help="print JSON")
    plan.set_defaults(func=_plan)
    cmp = sub.add_parser("compare", help="the paper's comparison: single- against dual-arm regrasp per placement pair")
    cmp.add_argument("--objects", nargs="+", default=["t_tube", "l_block", "box_part"],
                     help="built-in objects or mesh files")
    cmp.add_argument("--planners", nargs="+", default=list(PLANNERS), choices=PLANNERS)
    cmp.add_argument("--trials", type=arg.count, help="random-yaw trials per cell (default 100, or 10 with --quick)")
    cmp.add_argument("--quick", action="store_true", help="the quick preset: 10 trials per cell")
    cmp.add_argument("--planner-seeds", type=arg.count, default=1,
                     help="plan every trial this many times, each with its own planner seed (default 1)")
    cmp.add_argument("--placements", choices=["stable", "all"], default="stable",
                     help="the grid: the most stable placements (up to --max-placements) or every one")
    cmp.add_argument("--max-placements", type=arg.count, default=4, help="the grid's size with --placements stable (default 4)")
    cmp.add_argument("--workers", type=arg.count, default=max(1, os.cpu_count() or 1), help="parallel processes or actors")
    cmp.add_argument("--backend", choices=["local", "ray"], default="local")
    cmp.add_argument("--ray-address", help="a running Ray cluster (default: start one on this machine)")
    cmp.add_argument("--seed", type=arg.seed, default=0)
    _mesh_arguments(cmp, faces=False)
    cmp.add_argument("--out", type=arg.output_path, default="compare-results", help="results folder; running again resumes it")
    cmp.add_argument("--no-validate", action="store_true", help="trust the planners (no pybullet playback)")
    cmp.add_argument("--no-progress", action="store_true", help="no progress bar")
    cmp.add_argument("--json", action="store_true", help="print a JSON summary")
    cmp.set_defaults(func=_compare)
    objs = sub.add_parser("objects", help="write a procedural family of objects (STL) for learning")
    objs.add_argument("--family", type=arg.count, default=18, help="how many objects (the kinds in turn)")
    objs.add_argument("--kinds", nargs="+", help="only these kinds, --family of each")
    objs.add_argument("--seed", type=arg.seed, default=0)
    objs.add_argument("--out", type=arg.output_path, default="objects", help="folder for the STL and convex-piece OBJ files")
    objs.add_argument("--json", action="store_true", help="print JSON")
    objs.add_argument("--cad-part", action="store_true",
                      help="write the CAD-like part instead: cad_box.stl, in millimetres, with draft and fillets")
    objs.set_defaults(func=_objects)
    choose = sub.add_parser("choose", help="single or dual arm? the learned arm-count predictor's answer, for a task "
                                           "or for a whole object")
    _task_arguments(choose, required=False)
    choose.add_argument("--model", help="a model file (default: the shipped one)")
    choose.add_argument("--trials", type=arg.count, default=10,
                        help="for a whole object: random yaws per (initial, goal) cell (default 10)")
    choose.add_argument("--seed", type=arg.seed, default=0,
                        help="for a whole object: the yaws' seed; with --abstract-plans: the planners'")
    choose.add_argument("--abstract-plans", action="store_true",
                        help="decide the task by planning it with both modes without RRT (it plans: slower) instead of "
                             "the predictor")
    choose.add_argument("--plot", type=arg.output_path, help="for a whole object: draw the per-cell predictions into this "
                                                   "image file (PNG, SVG, PDF)")
    _mesh_arguments(choose)
    choose.add_argument("--json", action="store_true", help="print JSON")
    choose.set_defaults(func=_choose)
    prep = sub.add_parser("prepare", help="fill the disk cache for objects ahead of time (before a Ray job, say)")
    prep.add_argument("objects", nargs="+", help="built-in objects or mesh files")
    _mesh_arguments(prep)
    prep.set_defaults(func=_prepare)
    hmap = sub.add_parser("handover-map", help="the hand-over position by manipulability and approachability")
    hmap.add_argument("--out", type=arg.output_path, help="draw the map into this image file (PNG, SVG, PDF)")
    hmap.add_argument("--threshold", type=arg.positive, default=0.01, help="least manipulability sqrt(det(J J^T)) of an IK solution that counts "
                                                                     "as approaching (default 0.01)")
    hmap.add_argument("--json", action="store_true", help="print JSON")
    hmap.set_defaults(func=_handover_map)
    mx = sub.add_parser("export-minari", help="write expert episodes as a Minari dataset (offline RL, imitation)")
    mx.add_argument("--env", required=True, choices=["SingleArmRegrasp-v0", "DualArmRegrasp-v0"])
    mx.add_argument("--object", required=True, help="a built-in object or a mesh file")
    mx.add_argument("--expert", required=True, choices=PLANNERS, help="single on the single-arm env; dual or mixed on "
                                                                      "the dual-arm env")
    mx.add_argument("--episodes", type=arg.count, required=True, help="episodes, on reset seeds SEED, SEED + 1, ...")
    mx.add_argument("--dataset-id", type=arg.output_path, required=True, help="the Minari id, such as regrasp/l_block/single-v0")
    mx.add_argument("--seed", type=arg.seed, default=0, help="the first episode's reset seed, and the expert's")
    _mesh_arguments(mx, faces=False)
    mx.add_argument("--overwrite", action="store_true", help="replace a dataset of the same id")
    mx.add_argument("--no-progress", action="store_true", help="no progress bar")
    mx.add_argument("--json", action="store_true", help="print a JSON summary")
    mx.set_defaults(func=_export_minari)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``regrasp`` console script."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # --help, --version, or a bad argument (one line already printed)
        return int(e.code or 0)
    if not getattr(args, "func", None):  # a bare `regrasp`: say what there is, as an error
        parser.print_usage(sys.stderr)
        print("regrasp: a COMMAND is needed (see regrasp --help)", file=sys.stderr)
        return 2
    name = f"regrasp {args.command}"
    if os.environ.get("REGRASP_GYM_DEBUG"):  # the whole traceback, for bug reports
        return args.func(args)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print(f"{name}: interrupted", file=sys.stderr)
        return 130
    except OSError as e:  # an output that cannot be written, a file that cannot be read
        where = f" {e.filename}" if getattr(e, "filename", None) else ""
        print(f"{name}: cannot use{where}: {e.strerror or e}", file=sys.stderr)
        return 2
    except (ValueError, RuntimeError) as e:  # bad meshes, objects with no placement, no display...
        print(f"{name}: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
