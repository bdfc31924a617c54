"""``mrms replay DIR``: watch a recorded run in the browser, or export it as HTML."""

from __future__ import annotations

import argparse
import sys
from typing import Any

ORDER = 20


def _cmd_replay(args: argparse.Namespace) -> int:
    from mrms.results.result import Result
    from mrms.viz.replay import replay

    if args.html:  # before the (long) scene build; checked again when writing
        from mrms.results._outputs import check_output_file, run_files

        check_output_file(args.html, overwrite=args.overwrite,
                          inputs=[*run_files(args.run), *(args.arm or ())], option="--html")
    result = Result.load(args.run)
    options: dict[str, Any] = {
        "layout": args.layout, "spacing": args.spacing, "color_by": args.color_by,
        "trails": not args.no_trails, "speed": args.speed, "fps": args.fps,
        "geometry": args.geometry, "loop": not args.once,
        "arm_files": args.arm, "package_dirs": args.package_dir,
        "labels": not args.no_labels, "ghost": args.ghost,
    }
    if args.mp4 or args.gif:
        return _video(result, args, options)
    if args.html:
        from pathlib import Path

        rep = replay(result, serve=False, **options)
        rep.save_html(check_output_file(args.html, overwrite=args.overwrite,
                                        inputs=[*run_files(args.run), *(args.arm or ())],
                                        option="--html"))
        path = Path(args.html)
        size = path.stat().st_size
        print(f"wrote {path} ({size / 1e6:.2f} MB, {rep.n_frames} frames at {rep.fps:g} fps, "
              f"speed {rep.speed:g}); open it in a browser, no server needed")
        return 0
    rep = replay(result, host=args.host, port=args.port, open_browser=args.open, **options)
    try:  # from here on, Ctrl-C is the normal way out
        _warn_if_exposed(args.host)
        print(f"replay of {result.metadata.get('scenario') or args.run}: {rep.url}", flush=True)
        print("press Ctrl-C to stop the viewer", file=sys.stderr, flush=True)
        rep.serve_forever()
    except KeyboardInterrupt:
        print("stopped", file=sys.stderr)
    finally:
        rep.close()
    return 0


def _video(result: Any, args: argparse.Namespace, options: dict[str, Any]) -> int:
    from pathlib import Path

    from mrms.errors import ConfigError
    from mrms.viz.video import render_video

    if args.html:
        raise ConfigError("write a video or an HTML file, not both (--html with --mp4/--gif)")
    try:
        w, h = (int(x) for x in args.video_size.lower().split("x"))
    except ValueError as exc:
        raise ConfigError(f"--video-size must be WIDTHxHEIGHT, e.g. 1280x800, got "
                          f"{args.video_size!r}") from exc
    from mrms.results._outputs import check_output_file, run_files

    options = {k: v for k, v in options.items() if k not in ("fps", "speed", "loop")}
    inputs = [*run_files(args.run), *(args.arm or ())]
    for target in (args.mp4, args.gif):
        if target:
            option = "--mp4" if target == args.mp4 else "--gif"
            check_output_file(target, overwrite=args.overwrite, inputs=inputs, option=option)
    for target in (args.mp4, args.gif):
        if not target:
            continue
        fps = args.video_fps
        path = render_video(result, target, width=w, height=h, fps=fps, speed=args.speed,
                            progress=None if not args.quiet else False, **options)
        size = Path(path).stat().st_size
        print(f"wrote {path} ({size / 1e6:.2f} MB, {w}x{h})")
    return 0


def _warn_if_exposed(host: str) -> None:
    from mrms.viz.server import is_loopback

    if not is_loopback(host):
        print(f"warning: the viewer listens on {host}: other machines can reach it",
              file=sys.stderr)


def register(sub: Any) -> None:
    """Add ``mrms replay`` to the ``mrms`` parser."""
    p = sub.add_parser(
        "replay", help="replay a run in the browser (Meshcat) or export it as one HTML file",
        description="Replay a run written by `mrms run --out DIR`: every arm side by side, the "
                    "leader in gold. Without --html, serve it on 127.0.0.1 until Ctrl-C.")
    p.add_argument("run", metavar="DIR", help="folder holding result.npz (or the file itself)")
    p.add_argument("--html", metavar="OUT.html",
                   help="write one self-contained HTML file instead of serving")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an existing --html, --mp4 or --gif file")
    p.add_argument("--arm", action="append", metavar="PATH",
                   help="description file to use instead of the one the run recorded (moved "
                   "or edited); once for every arm, or once per description the run used")
    p.add_argument("--package-dir", action="append", metavar="DIR",
                   help="folder for package:// meshes, replacing the recorded ones (repeatable)")
    p.add_argument("--mp4", metavar="OUT.mp4",
                   help="render a video (headless Chromium + ffmpeg) instead of serving")
    p.add_argument("--gif", metavar="OUT.gif", help="render an animated GIF instead of serving")
    p.add_argument("--video-size", default="1280x800", metavar="WxH",
                   help="video frame size in pixels (default 1280x800)")
    p.add_argument("--video-fps", type=float,
                   help="video frames per second (default 30 for MP4, 10 for GIF)")
    p.add_argument("--quiet", action="store_true", help="no progress bar while rendering")
    p.add_argument("--fps", type=float, default=30, help="animation frames per second (30)")
    p.add_argument("--speed", type=float, default=1.0, help="playback speed, 1 = real time")
    p.add_argument("--geometry", choices=("light", "visual", "collision"), default="light",
                   help="meshes to draw: light (default; visual meshes decimated to 20k "
                   "triangles per arm), visual (full), collision")
    p.add_argument("--full-visuals", action="store_const", const="visual", dest="geometry",
                   help="draw the full visual meshes (same as --geometry visual)")
    p.add_argument("--color-by", choices=("index", "error", "material"), default="index",
                   help="colours: one per follower (default), by current sync error (blue to "
                   "red), or the description's own materials")
    p.add_argument("--layout", choices=("auto", "row", "rows", "circle"), default="auto",
                   help="arm placement: auto (default: one row or several, whichever draws "
                   "the arms largest), row, rows, circle")
    p.add_argument("--spacing", type=float, help="distance between bases [m] (from the reach)")
    p.add_argument("--no-trails", action="store_true", help="do not draw end-effector paths")
    p.add_argument("--no-labels", action="store_true",
                   help="do not write 'leader' / 'follower i' over the arms")
    p.add_argument("--ghost", action="store_true",
                   help="draw the leader's pose as a translucent ghost on every follower")
    p.add_argument("--once", action="store_true", help="play once instead of looping")
    p.add_argument("--host", default="127.0.0.1",
                   help="interface to serve on (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=int, help="web port (default: first free from 7000)")
    p.add_argument("--open", action="store_true", help="open the viewer in the default browser")
    p.set_defaults(func=_cmd_replay)


# ------------------------------------------------------------ mrms run --view
_WAIT_FOR_BROWSER_S = 60.0


def start_live_view(sim: Any, args: argparse.Namespace) -> Any:
    """Attach a :class:`mrms.viz.LiveView` to ``sim`` for ``mrms run --view``.

    In a terminal, the run waits (up to a minute) for a browser to connect,
    so that it is seen from the start.
    """
    from mrms.viz.live import LiveView

    view = LiveView.attach(sim, host=args.view_host, port=args.view_port)
    _warn_if_exposed(args.view_host)
    print(f"live view: {view.url}", file=sys.stderr, flush=True)
    if sys.stdin.isatty():
        print(f"waiting up to {_WAIT_FOR_BROWSER_S:g} s for a browser to open it...",
              file=sys.stderr, flush=True)
        view.server.wait_for_client(_WAIT_FOR_BROWSER_S)
    return view


def finish_live_view(view: Any, result: Any) -> None:
    """After ``mrms run --view``: loop a replay of the run; in a terminal, serve until Ctrl-C."""
    try:
        view.show_result(result)
        s = view.stats()
        print(f"live view: drew {s['frames_drawn']} of {s['calls']} samples in "
              f"{s['draw_time_s']:.2f} s", file=sys.stderr)
        if sys.stdin.isatty():
            print(f"replaying the run at {view.url}; press Ctrl-C to exit", file=sys.stderr,
                  flush=True)
            try:
                view.server.serve_forever()
            except KeyboardInterrupt:
                pass
    finally:
        view.close()
