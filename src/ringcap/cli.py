"""``ringcap <verb>``: what users do by hand (synthesise a bout, inspect files, validate a config, import 2D).

The workflow itself runs through ``snakemake``; these verbs call the same library functions.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import Sequence

from ringcap.errors import RingcapError

REPO_SCHEMAS = Path(__file__).resolve().parents[2] / "workflow" / "schemas"


def _synth(args: argparse.Namespace) -> int:
    from ringcap.synth import SynthSettings, synthesize_bout

    settings = SynthSettings(bout_id=args.bout_id, seed=args.seed, seconds=args.seconds, fps=args.fps,
                             n_cameras=args.cameras, width=args.width, height=args.height,
                             referee=args.referee, n_outside=args.n_outside)
    files = synthesize_bout(settings, Path(args.out))
    sys.stdout.write(f"wrote {files}\n")
    return 0


def _inspect(args: argparse.Namespace) -> int:
    path = Path(args.path)
    if path.suffix == ".parquet":
        import pyarrow.parquet as pq

        from ringcap.io.parquet import read_metadata

        meta = pq.read_metadata(path)
        sys.stdout.write(f"{path}: {meta.num_rows} rows\n{pq.read_schema(path).remove_metadata()}\n")
        sys.stdout.write(json.dumps(read_metadata(path), indent=1) + "\n")
    else:
        from ringcap.io.calibration import describe_rig, read_calibration

        sys.stdout.write(describe_rig(read_calibration(path, args.format)) + "\n")
    return 0


def _validate(args: argparse.Namespace) -> int:
    import yaml

    from ringcap.io.sheet import load_bouts, load_schema, validate_config

    schemas = Path(args.schemas)
    config = yaml.safe_load(Path(args.config).read_text(encoding="utf-8"))
    validate_config(config, load_schema(schemas / "config.schema.yaml"))
    bouts = load_bouts(config["bouts"], load_schema(schemas / "bouts.schema.yaml"), config["camera_sets"])
    pairs = sum(len(b.camera_sets) for b in bouts.values())
    sys.stdout.write(f"{args.config}: valid; {len(bouts)} bouts, {pairs} bout x camera set pairs\n")
    return 0


def _import_keypoints(args: argparse.Namespace) -> int:
    from ringcap.io.keypoint_json import read_coco_keypoints_json, read_openpose_dir
    from ringcap.io.keypoints2d import write_keypoints2d

    if args.format == "openpose":
        kp = read_openpose_dir(args.source, args.camera)
    else:
        kp = read_coco_keypoints_json(args.source, args.camera)
    write_keypoints2d(kp, args.out, {"camera": args.camera, "source": str(args.source)})
    sys.stdout.write(f"wrote {len(kp)} detections of camera {args.camera!r} to {args.out}\n")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ringcap", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="verb", required=True)

    p = sub.add_parser("synth", help="generate one synthetic bout (videos, calibration, ground truth)")
    p.add_argument("--out", required=True, help="output directory of the bout")
    p.add_argument("--bout-id", default="synth01")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--seconds", type=float, default=8.0, help="bout length, s")
    p.add_argument("--fps", type=float, default=30.0, help="frame rate, Hz")
    p.add_argument("--cameras", type=int, default=4, help="number of cameras (2-8)")
    p.add_argument("--width", type=int, default=640, help="image width, px")
    p.add_argument("--height", type=int, default=480, help="image height, px")
    p.add_argument("--referee", action="store_true", help="a referee in the ring (role 'referee' in the truth)")
    p.add_argument("--n-outside", type=int, default=0, help="people standing or walking outside the ropes")
    p.set_defaults(func=_synth)

    p = sub.add_parser("inspect", help="describe a calibration file or a ringcap Parquet table")
    p.add_argument("path")
    p.add_argument("--format", default=None, help="calibration format (default: detect)")
    p.set_defaults(func=_inspect)

    p = sub.add_parser("validate", help="validate a config and its bout sheet")
    p.add_argument("--config", default="config/config.yaml")
    p.add_argument("--schemas", default=str(REPO_SCHEMAS))
    p.set_defaults(func=_validate)

    p = sub.add_parser("import-keypoints", help="convert one camera's 2D keypoint JSON to a keypoints Parquet")
    p.add_argument("source", help="OpenPose JSON directory, or a COCO-17 keypoint JSON file")
    p.add_argument("--camera", required=True)
    p.add_argument("--format", choices=("openpose", "coco17"), default="openpose")
    p.add_argument("--out", required=True)
    p.set_defaults(func=_import_keypoints)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(args.func(args))
    except RingcapError as exc:
        sys.stderr.write(f"ringcap {args.verb}: {type(exc).__name__}: {exc}\n")
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
