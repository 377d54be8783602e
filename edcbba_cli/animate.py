"""``edcbba animate``: one run drawn round by round, as a GIF or an mp4."""

from __future__ import annotations

from pathlib import Path

import typer

from edcbba.spec import RunSpec
from edcbba_cli.output import console, fail
from edcbba_cli.scenarios import load_point


def animate(
    scenario: Path = typer.Argument(..., help="scenario YAML file"),
    out: Path = typer.Option(..., "--out", help="animation file: FILE.gif or FILE.mp4"),
    replicate: int = typer.Option(0, "--replicate", help="which replicate to draw"),
    point: int = typer.Option(0, "--point", help="which sweep point (0 = the first)"),
    fps: float = typer.Option(2.0, "--fps", help="rounds per second"),
) -> None:
    """Draw one run round by round: paths as they form, senders, frames lost.

    Sync mode: one frame per round; async mode: one per slice of round_s. The run is
    simulated once, traced; a GIF needs Pillow (it comes with matplotlib), an mp4
    needs ffmpeg.
    """
    try:
        from analysis.animation import MissingToolError, animate_run
        from edcbba.replay import replay
    except ImportError as exc:
        fail(f"animate needs the plotting extra ({exc.name} missing): pip install 'edcbba[plot]'")
    if out.suffix.lower() not in (".gif", ".mp4"):
        fail(f"--out = {str(out)!r}: must end in .gif or .mp4")
    if not out.parent.is_dir():
        fail(f"--out = {str(out)!r}: folder {str(out.parent)!r} does not exist")
    if not fps > 0:
        fail(f"--fps = {fps}: must be positive")
    sc, swept, resolved = load_point(scenario, replicate, point)
    run = replay(RunSpec(resolved, replicate))
    others = ", ".join(f"{k}={v}" for k, v in swept.items())
    title = f"{sc.name}, {resolved.algorithm.protocol}, replicate {replicate}" + (
        f", {others}" if others else ""
    )
    try:
        n_frames = animate_run(run, title, out, fps)
    except MissingToolError as exc:
        fail(str(exc))
    except OSError as exc:
        fail(f"--out = {str(out)!r}: {exc.strerror or exc}")
    console.print(f"wrote {out} ({n_frames} rounds)")
