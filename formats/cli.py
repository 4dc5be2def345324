"""hypergoal-dataset: convert demos between the project's robomimic HDF5 and LeRobot v3.0 dataset folders."""

from __future__ import annotations

import sys
from pathlib import Path

from hypergoal.cli_util import add_common_options, make_parser, parse_args, positive_int, print_summary, run_cli
from hypergoal.formats.cache import is_lerobot_folder
from hypergoal.formats.keys import FormatError, KeyMap

FORMATS = ("lerobot", "robomimic")


def parser():
    p = make_parser("hypergoal-dataset", __doc__.splitlines()[0], json_option=False)
    commands = p.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                help="convert (hypergoal-dataset COMMAND --help lists its options)")
    convert = commands.add_parser(
        "convert", help="IN (an HDF5 file or a LeRobot folder) -> OUT in the --to format", epilog=p.epilog,
        formatter_class=p.formatter_class,
        description="Convert IN into OUT one episode at a time. Camera frames are re-encoded (LeRobot: MP4, lossy; "
                    "robomimic: raw uint8); every other value is copied exactly.")
    convert.add_argument("src", metavar="IN", type=Path, help="a demo HDF5 file or a LeRobot dataset folder")
    convert.add_argument("out", metavar="OUT", type=Path, help="the HDF5 file or the folder to write")
    convert.add_argument("--to", required=True, choices=FORMATS, help="the format of OUT")
    convert.add_argument("--keys", type=Path, help="key mapping YAML (default: this project's names; "
                                                   "docs/lerobot.md lists the fields)")
    convert.add_argument("--fps", type=positive_int,
                         help="frame rate [Hz] for --to lerobot (default: the control rate the demo file records)")
    convert.add_argument("--codec", default="libsvtav1", help="video encoder for --to lerobot (default libsvtav1, "
                                                              "as LeRobot's own; libx264 also works)")
    convert.add_argument("--crf", type=int, default=30, help="video quality for --to lerobot: lower keeps more detail "
                                                             "and takes more space (default 30)")
    convert.add_argument("--force", action="store_true", help="overwrite an existing OUT")
    add_common_options(convert)
    return p


def _main(argv: list[str] | None) -> int:
    args = parse_args(parser(), argv)
    from hypergoal.formats.convert import to_lerobot, to_robomimic
    from hypergoal.formats.video import VideoSettings

    keys = KeyMap.load(args.keys)
    source_is_lerobot = is_lerobot_folder(args.src)
    if args.to == "lerobot":
        if source_is_lerobot:
            raise FormatError(f"{args.src} is already a LeRobot folder; pass --to robomimic to convert it to HDF5.")
        summary = to_lerobot(args.src, args.out, keys, VideoSettings(codec=args.codec, crf=args.crf), fps=args.fps,
                             force=args.force)
    else:
        if not source_is_lerobot:
            raise FormatError(f"{args.src} is not a LeRobot dataset folder (no meta/info.json); pass --to lerobot "
                              f"to convert an HDF5 file, or name the folder that holds meta/.")
        summary = to_robomimic(args.src, args.out, keys, force=args.force)
    line = (f"{summary['episodes']} episodes, {summary['frames']} frames: {args.src} -> {args.out} "
            f"({summary['format']})")
    if summary.get("ignored_features"):
        line += f"; not mapped, left out: {', '.join(summary['ignored_features'])}"
    print_summary([line], summary, args.json)
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_cli(_main, argv)


if __name__ == "__main__":
    sys.exit(main())
