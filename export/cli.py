"""hypergoal-export: a checkpoint becomes an ONNX bundle the torch-free runtime can run.

    hypergoal-export run/model.pt --out bundle/ [--int8 | --fp16] [--opset N] [--force] [--sign KEY]

The exit codes are listed by --help.
"""

from __future__ import annotations

import sys

from hypergoal.cli_util import EXIT_ERROR, EXIT_OK, EXIT_USAGE, make_parser, parse_args, print_summary, run_cli
from hypergoal.export.bundle import INT8_MAX_JOINT_ERROR_RAD, export_bundle
from hypergoal.export.onnx_io import DEFAULT_OPSET


def _main(argv: list[str] | None) -> int:
    p = make_parser("hypergoal-export", __doc__.splitlines()[0], codes=(EXIT_OK, EXIT_ERROR, EXIT_USAGE),
                    meanings={EXIT_OK: "exported: the bundle is written and verified",
                              EXIT_ERROR: "bad input or a failed check (parity, int8 error); nothing written"},
                    log_level="INFO")
    p.add_argument("checkpoint", help="model.pt written by hypergoal-train")
    p.add_argument("--out", required=True, help="bundle folder to write")
    shrink = p.add_mutually_exclusive_group()
    shrink.add_argument("--int8", action="store_true",
                        help="dynamic int8 quantisation of the hypernetwork's (or GCBC policy's) weights")
    shrink.add_argument("--fp16", action="store_true",
                        help="store those weights as float16 (half the file; computed in float32)")
    p.add_argument("--int8-max-error-rad", type=float, default=INT8_MAX_JOINT_ERROR_RAD,
                   help="refuse an int8 bundle whose joint targets move further than this from fp32 [rad]")
    p.add_argument("--opset", type=int, default=DEFAULT_OPSET, help=f"ONNX opset (default {DEFAULT_OPSET})")
    p.add_argument("--epsilon", type=float, default=None,
                   help="goal threshold (latent distance) instead of the one the checkpoint carries; needed for a "
                        "checkpoint that carries none when its validation demos are not readable here")
    p.add_argument("--robot", default="panda", help="robot description in config/robots/")
    p.add_argument("--dynamo", action="store_true", help="use torch's torch.export-based ONNX exporter")
    p.add_argument("--force", action="store_true", help="replace a non-empty --out")
    p.add_argument("--sign", default=None, metavar="KEY",
                   help="sign the bundle's digest list with this Ed25519 private key (PEM; hypergoal-run --trust "
                        "checks it; needs the trust extra)")
    args = parse_args(p, argv)
    result = export_bundle(args.checkpoint, args.out, int8=args.int8, fp16=args.fp16, opset=args.opset,
                           force=args.force, dynamo=args.dynamo, epsilon=args.epsilon, robot=args.robot,
                           int8_max_error_rad=args.int8_max_error_rad, sign_key=args.sign)
    size = sum(result.files.values())
    lines = [f"{result.variant} bundle in {result.out}: {', '.join(result.files)} ({size / 1e6:.1f} MB) "
             f"in {result.seconds:.1f} s"]
    print_summary(lines, {"out": str(result.out), "variant": result.variant, "parity": result.parity,
                          "calibration": result.calibration, "epsilon": result.epsilon, "files": result.files,
                          "bytes": size, "seconds": round(result.seconds, 2)}, args.json)
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_cli(_main, argv)


if __name__ == "__main__":
    sys.exit(main())
