"""`gaitgen robustness`: the standard suite of pushes, bumps, slopes and model errors on one result."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from gaitgen.cli.playback import output
from gaitgen.cli.support import command, emit, result_of
from gaitgen.errors import UsageError
from gaitgen.options import positive


def cmd_robustness(args: argparse.Namespace) -> None:
    from gaitgen.checks.robustness import polar_plot, robustness, write_csv
    from gaitgen.evolve.files import run_lock
    from gaitgen.storage import atomic_write, writable

    result = result_of(args, Path(args.result), policy=True)  # a bad file is refused before anything runs
    if args.case is not None:
        return _some_cases(args, result)
    if args.video is not None:
        raise UsageError("--video films one case: name it with --case (e.g. --case bump/1.5cm)")
    out = Path(args.out) if args.out else Path("runs") / "robustness" / result.name
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out} exists and is not a directory")
    # evolve's lock: a second run into this --out is refused at once, and a Ctrl-C (or any failure)
    # before a file is written removes an --out that this run created
    with run_lock(out):
        writable(out / "cases.csv")
        summary: dict[str, Any] = robustness(result, args.seconds, args.workers)
        files = {"plot": out / "push.png", "csv": out / "cases.csv", "json": out / "robustness.json"}
        polar_plot(summary, files["plot"])
        write_csv(files["csv"], summary["cases"])
        summary["files"] = {k: str(v) for k, v in files.items()}
        atomic_write(files["json"], (json.dumps(summary, indent=1) + "\n").encode())
    emit(summary, args.json, _human)


def _some_cases(args: argparse.Namespace, result) -> None:
    """`--case`: only the named cases (and the nominal one), a table of them, no suite files; with
    `--video`, the one named case filmed in its world (its bumps drawn)."""
    from gaitgen.checks.robustness import run_cases, select, suite

    cases = select(suite(result, args.seconds), args.case)
    if args.video is not None and len(cases) != 2:
        raise UsageError(f"--video films one case; --case {args.case} names {len(cases) - 1}")
    rows, traj = run_cases(result, cases, args.seconds, args.workers, keep_qpos=args.video is not None)
    summary: dict[str, Any] = {"name": result.name, "gait": result.gait.name, "seconds": args.seconds,
                               "survived": sum(not r["fell"] for r in rows), "total": len(rows),
                               "steps_simulated": traj.steps_simulated, "cases": rows}
    if args.video is not None:
        from gaitgen.playback.replay import video_frames
        from gaitgen.sim.render import VIDEO_FPS, frames, save_video

        qpos = video_frames(traj, row=1)
        model = cases[1].world.model(result.robot)
        summary["video"] = str(args.video)
        summary["video_frames"] = save_video(frames(result.robot, qpos, model=model), args.video, VIDEO_FPS,
                                             total=len(qpos))
    emit(summary, args.json, _human_cases)


def _human_cases(s: dict[str, Any]) -> None:
    print(f"{s['gait']} ({s['name']}), {s['seconds']:g} s a case after the settle: {s['survived']} of {s['total']} "
          f"cases without a fall")
    _case_table(s["cases"], 32)
    if "video" in s:
        print(f"wrote {s['video']} ({s['video_frames']} frames)")


def _case_table(rows: list[dict], width: int) -> None:
    print(f"{'case':<{width}}{'outcome':>20}{'distance (m)':>14}")
    for r in rows:
        print(f"{r['name']:<{width}}{_outcome(r):>20}{r['distance_m']:>14.2f}")


def _outcome(r: dict) -> str:
    """"ok", or when and which way a case fell ("fell 5.2 s backward")."""
    if not (r["fell"] and r["fall_time_s"] is not None):
        return _mark([r])
    return f"fell {r['fall_time_s']:.1f} s" + (f" {r['fell_to']}" if r.get("fell_to") else "")


def _mark(rows: list[dict]) -> str:
    fell = sum(r["fell"] for r in rows)
    return "ok" if not fell else ("FELL" if fell == len(rows) else f"{fell}/{len(rows)} fell")


def _human(s: dict[str, Any]) -> None:
    from gaitgen.checks.robustness import falls_text

    cases = s["cases"]
    nominal = cases[0]
    print(f"{s['gait']} ({s['name']}), {s['seconds']:g} s a case after the settle: {s['survived']} of {s['total']} "
          f"cases without a fall ({s['wall_s']:.0f} s); nominal: {nominal['distance_m']:.2f} m, "
          f"{'fell' if nominal['fell'] else 'no fall'}")
    pushes = [r for r in cases if r["group"] == "push"]
    impulses = sorted({r["value"] for r in pushes})
    times = ", ".join(f"{t:.2f}" for t in s["push_times_s"])
    print(f"\npushes (N s) at {times} s, the 4 phases; a cell: falls among the 4; max: survived at all 4")
    print(f"{'direction':<12}" + "".join(f"{v:>9g}" for v in impulses) + f"{'max':>7}")
    for direction, best in s["max_push_Ns"].items():
        cells = [_mark([r for r in pushes if r["direction"] == direction and r["value"] == v]) for v in impulses]
        print(f"{direction:<12}" + "".join(f"{c:>9}" for c in cells) + f"{best:>7g}")
    print()
    _case_table([r for r in cases if r["group"] not in ("push", "nominal")], 24)
    slope = s["max_slope_deg"]
    print(f"\nmax bump {s['max_bump_m'] * 100:g} cm (crossed {s['max_bump_crossed_m'] * 100:g} cm); "
          f"max slope up {slope['up']:g}, down {slope['down']:g}, "
          f"side {slope['side']:g} deg; friction x{s['friction_range'][0]:g}-{s['friction_range'][1]:g}, "
          f"mass x{s['mass_range'][0]:g}-{s['mass_range'][1]:g}, servo gain x{s['servo_gain_range'][0]:g}-"
          f"{s['servo_gain_range'][1]:g}, delay up to {s['max_delay_ms']:g} ms")
    starts = s["perturbed_starts"]
    sigmas = ", ".join(f"{x:g}" for x in starts["sigma_rad"])
    print(f"perturbed starts (joint angles + N(0, sigma), sigma {sigmas} rad): survived {starts['survived']} of "
          f"{starts['total']}")
    if any(s["falls_to"].values()):
        print(f"falls, the way the torso went: {falls_text(s['falls_to'])}")
    print(f"wrote {s['files']['plot']}, {s['files']['csv']}, {s['files']['json']}")


def add_commands(sub: argparse._SubParsersAction) -> None:
    parser = command(sub, "robustness", "the standard suite of pushes, bumps, slopes, friction, mass, servo gain "
                     "and delay on one result: table, polar plot of push tolerance, CSV of cases", cmd_robustness)
    parser.add_argument("result", metavar="RESULT.json")
    parser.add_argument("--seconds", type=positive(float, "--seconds"), default=10.0,
                        help="episode of each case after the settle (default 10)")
    parser.add_argument("--out", metavar="DIR", help="where push.png, cases.csv and robustness.json go "
                        "(default runs/robustness/NAME)")
    parser.add_argument("--workers", type=positive(int, "--workers"), default=2, help="physics threads (default 2)")
    parser.add_argument("--case", metavar="NAME", help="run only these cases (and the nominal one) and write no "
                        "suite files: a case's name as cases.csv gives it (bump/1.5cm) or a part of it (bump, "
                        "push/back)")
    parser.add_argument("--video", metavar="PATH.mp4", type=output("--video", ".mp4"),
                        help="with a --case that names one case: a video of it in its world (its bumps drawn)")
