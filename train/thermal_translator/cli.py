"""Command line: ``python -m thermal_translator {train,export} ...`` (see ``train/README.md``)."""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path

import torch

from .data import DataError, DomainFrames, parse_size, resolve_sources


def _add_data_args(p: argparse.ArgumentParser, required: bool) -> None:
    p.add_argument("--root", help="dataset root with the STheReO layout <root>/<seq>/image/stereo_thermal_14_left/")
    p.add_argument("--night", required=required, help="night sequences or frame folders, comma-separated")
    p.add_argument("--day", required=required, help="day sequences or frame folders, comma-separated")
    p.add_argument("--every", type=int, default=10, help="keep every N-th frame (paper: 10)")
    p.add_argument("--limit", type=int, help="at most this many frames per domain")


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m thermal_translator", description=__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True)

    t = sub.add_parser("train", help="train the translator (munit) or the CycleGAN baseline")
    t.add_argument("--model", choices=("munit", "cyclegan"), default="munit")
    _add_data_args(t, required=True)
    t.add_argument("--out", required=True, help="run folder: checkpoint.pt, train_log.jsonl, training_info.json")
    t.add_argument("--resolution", default="400x640", help="model input HxW (paper 400x640)")
    t.add_argument("--crop", help="random training crop HxW at the same scale (default: whole frame)")
    t.add_argument("--top-crop", type=float,
                   help="keep the top fraction of every frame's rows before anything else "
                        "(the paper's 640x400 of 640x512: 0.78125; default: all rows)")
    t.add_argument("--channels", type=int, choices=(1, 3), default=1)
    g = t.add_argument_group("translator (munit) size")
    g.add_argument("--dim", type=int, default=64)
    g.add_argument("--n-res", type=int, default=4)
    g.add_argument("--n-downsample", type=int, default=2)
    g.add_argument("--style-dim", type=int, default=8)
    g.add_argument("--mlp-dim", type=int, default=256)
    g = t.add_argument_group("cyclegan size")
    g.add_argument("--ngf", type=int, default=64)
    g.add_argument("--n-blocks", type=int, default=9)
    g = t.add_argument_group("discriminators")
    g.add_argument("--dis-dim", type=int, default=64)
    g.add_argument("--dis-layers", type=int, default=4)
    g.add_argument("--dis-scales", type=int, default=1, help="1 = PatchGAN; 3 = MUNIT's MsImageDis")
    g = t.add_argument_group("optimisation")
    g.add_argument("--iterations", type=int, default=60_000, help="target iteration count (paper 60k)")
    g.add_argument("--max-minutes", type=float, help="stop this call after this much wall time")
    g.add_argument("--batch", type=int, default=1)
    g.add_argument("--lr", type=float, help="default 1e-4 (munit), 2e-4 (cyclegan)")
    g.add_argument("--lr-step", type=int, default=100_000)
    g.add_argument("--weight-decay", type=float, default=1e-4)
    g = t.add_argument_group("loss weights")
    g.add_argument("--gan-w", type=float, default=1.0)
    g.add_argument("--recon-x-w", type=float, default=20.0)
    g.add_argument("--recon-c-w", type=float, default=10.0)
    g.add_argument("--recon-s-w", type=float, default=10.0)
    g.add_argument("--log-w", type=float, default=20.0)
    g.add_argument("--domain-w", type=float, default=5.0)
    g.add_argument("--recon-cyc-w", type=float, default=0.0, help="sRGB-TIR uses 5")
    g.add_argument("--cycle-w", type=float, default=10.0, help="cyclegan")
    g.add_argument("--identity-w", type=float, default=5.0, help="cyclegan")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--threads", type=int, help="torch.set_num_threads (default: torch's choice)")
    t.add_argument("--log-every", type=int, default=50)
    t.add_argument("--checkpoint-every", type=int, default=500)
    t.add_argument("--resume", action="store_true", help="continue from <out>/checkpoint.pt")
    t.add_argument("--export", help="after training, export the model(s) into this folder")
    t.add_argument("--reference-out", help="with --export: write reference inputs/outputs here")

    e = sub.add_parser("export", help="export a checkpoint to ONNX (+ styles.json)")
    e.add_argument("--checkpoint", required=True)
    e.add_argument("--out", required=True, help="folder for the .onnx files and styles.json")
    e.add_argument("--resolution", help="export HxW (default: the training resolution)")
    e.add_argument("--styles", type=int, default=5, help="number of N(0,I) style codes seed0..")
    e.add_argument("--reference-out", help="write a reference input/style/output for parity tests")
    e.add_argument("--reference-frame", help="a raw 16-bit frame to use as the reference input")
    e.add_argument("--tolerance", type=float, default=1e-4, help="max |ORT - PyTorch| allowed")
    g = e.add_argument_group("day_mean style (optional)")
    g.add_argument("--root")
    g.add_argument("--day", help="day frames whose mean day-style code is saved as 'day_mean'")
    g.add_argument("--every", type=int, default=10)
    g.add_argument("--limit", type=int, default=200)

    q = sub.add_parser("quantize", help="static int8 quantisation of an exported graph")
    q.add_argument("--model", required=True, help="an exported translator.onnx or cyclegan.onnx")
    q.add_argument("--out", required=True, help="the quantised graph to write")
    q.add_argument("--root", help="dataset root of the calibration frames")
    q.add_argument("--frames", required=True, help="calibration sequences or folders, comma-separated")
    q.add_argument("--every", type=int, default=10)
    q.add_argument("--limit", type=int, default=64, help="calibration frames")

    sp = sub.add_parser("sample", help="save a PNG grid of translations of a few frames")
    sp.add_argument("--checkpoint", required=True)
    sp.add_argument("--frames", required=True, help="sequences or folders of frames, comma-separated")
    sp.add_argument("--root")
    sp.add_argument("--every", type=int, default=1)
    sp.add_argument("--limit", type=int, default=4, help="number of frames (rows)")
    sp.add_argument("--resolution", help="HxW (default: the training resolution)")
    sp.add_argument("--styles", type=int, default=3, help="style codes seed0.. (columns)")
    sp.add_argument("--out", required=True, help="PNG file to write")
    return ap


def _command_line(argv: list[str]) -> str:
    return "python -m thermal_translator " + " ".join(shlex.quote(a) for a in argv)


def _load_domains(args, resolution, channels, top_crop=None):
    night = DomainFrames.load(
        "night", resolve_sources(args.root, args.night), resolution, channels, args.every,
        args.limit, top_crop,
    )
    day = DomainFrames.load(
        "day", resolve_sources(args.root, args.day), resolution, channels, args.every,
        args.limit, top_crop,
    )
    return night, day


def cmd_train(args, argv) -> int:
    from .trainer import TrainConfig, build_trainer, load_checkpoint, train, trainer_from_checkpoint

    if args.threads:
        torch.set_num_threads(args.threads)
    out = Path(args.out)
    resume = None
    if args.resume:
        resume = load_checkpoint(out / "checkpoint.pt")
        cfg = TrainConfig.from_dict(resume["train_config"])
        cfg.iterations = args.iterations
        trainer = trainer_from_checkpoint(resume, cfg)
        channels = int(resume["model_config"]["channels"])
    else:
        res = parse_size(args.resolution)
        cfg = TrainConfig(
            resolution=res,
            crop=parse_size(args.crop) if args.crop else None,
            top_crop=args.top_crop,
            batch=args.batch,
            iterations=args.iterations,
            lr=args.lr if args.lr is not None else (1e-4 if args.model == "munit" else 2e-4),
            weight_decay=args.weight_decay,
            lr_step=args.lr_step,
            gan_w=args.gan_w,
            recon_x_w=args.recon_x_w,
            recon_c_w=args.recon_c_w,
            recon_s_w=args.recon_s_w,
            log_w=args.log_w,
            domain_w=args.domain_w,
            recon_cyc_w=args.recon_cyc_w,
            cycle_w=args.cycle_w,
            identity_w=args.identity_w,
            dis_dim=args.dis_dim,
            dis_n_layer=args.dis_layers,
            dis_scales=args.dis_scales,
            seed=args.seed,
        )
        if args.model == "munit":
            mcfg = dict(
                channels=args.channels, dim=args.dim, n_res=args.n_res,
                n_downsample=args.n_downsample, style_dim=args.style_dim, mlp_dim=args.mlp_dim,
            )
        else:
            mcfg = dict(channels=args.channels, ngf=args.ngf, n_blocks=args.n_blocks,
                        n_downsample=args.n_downsample)
        torch.manual_seed(cfg.seed)
        trainer = build_trainer(args.model, mcfg, cfg)
        channels = args.channels
    _check_sizes(trainer, cfg)
    t0 = time.perf_counter()
    night, day = _load_domains(args, cfg.resolution, channels, cfg.top_crop)
    print(f"loaded {len(night)} night and {len(day)} day frames at {cfg.resolution} "
          f"in {time.perf_counter() - t0:.1f} s; {sum(p.numel() for p in trainer.parameters())} "
          f"parameters; {torch.get_num_threads()} threads", flush=True)

    def on_log(rec):
        items = " ".join(f"{k}={v:.4g}" for k, v in rec.items() if k not in ("iteration",))
        print(f"it {rec['iteration']}: {items}", flush=True)

    state = train(
        trainer, night, day, out,
        resume=resume,
        max_seconds=args.max_minutes * 60 if args.max_minutes else None,
        log_every=args.log_every,
        checkpoint_every=args.checkpoint_every,
        command=_command_line(argv),
        on_log=on_log,
    )
    print(f"stopped at iteration {state.iteration}/{cfg.iterations} after {state.elapsed_s:.1f} s "
          f"of training; checkpoint {out / 'checkpoint.pt'}", flush=True)
    if args.export:
        from .export import export_checkpoint
        from .trainer import load_checkpoint as _load

        summary = export_checkpoint(_load(out / "checkpoint.pt"), args.export,
                                    reference_out=args.reference_out)
        print(json.dumps(summary, indent=2))
    return 0


def _check_sizes(trainer, cfg) -> None:
    """Fail early (with a clear message) on sizes the networks cannot take."""
    h, w = cfg.crop or cfg.resolution
    rh, rw = cfg.resolution
    mc = trainer.model_config()
    factor = 2 ** mc.get("n_downsample", 2)
    for name, (a, b) in (("resolution", (rh, rw)), ("crop", (h, w))):
        if a % factor or b % factor:
            raise DataError(f"{name} {a}x{b} must be divisible by {factor} (2^n_downsample)")
    need = 2 ** (cfg.dis_n_layer + cfg.dis_scales - 1)
    if min(h, w) < need:
        raise DataError(f"crop {h}x{w} too small for {cfg.dis_n_layer}-layer, "
                        f"{cfg.dis_scales}-scale discriminators (need ≥ {need})")


def cmd_export(args) -> int:
    from .export import export_checkpoint
    from .trainer import load_checkpoint

    ck = load_checkpoint(args.checkpoint)
    res = parse_size(args.resolution) if args.resolution else None
    day_frames = None
    if args.day:
        r = res or tuple(ck["train_config"]["resolution"])
        day_frames = DomainFrames.load(
            "day", resolve_sources(args.root, args.day), r, int(ck["model_config"]["channels"]),
            args.every, args.limit, ck["train_config"].get("top_crop"),
        ).frames
    summary = export_checkpoint(
        ck, args.out, resolution=res, n_styles=args.styles, day_style_frames=day_frames,
        reference_out=args.reference_out, reference_frame=args.reference_frame,
        tolerance=args.tolerance,
    )
    print(json.dumps(summary, indent=2))
    return 0


def cmd_sample(args) -> int:
    from .export import style_codes
    from .samples import save_grid, translation_grid
    from .trainer import load_checkpoint, trainer_from_checkpoint

    ck = load_checkpoint(args.checkpoint)
    trainer = trainer_from_checkpoint(ck)
    res = parse_size(args.resolution) if args.resolution else tuple(ck["train_config"]["resolution"])
    frames = DomainFrames.load(
        "frames", resolve_sources(args.root, args.frames), res,
        int(ck["model_config"]["channels"]), args.every, args.limit,
        ck["train_config"].get("top_crop"),
    ).frames
    styles = None
    if ck["kind"] == "munit":
        codes = style_codes(int(ck["model_config"]["style_dim"]), args.styles)
        styles = [torch.tensor(v) for v in codes.values()]
    save_grid(translation_grid(trainer, frames, styles), args.out)
    print(f"wrote {args.out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    try:
        if args.cmd == "train":
            return cmd_train(args, argv)
        if args.cmd == "sample":
            return cmd_sample(args)
        if args.cmd == "quantize":
            from .quantize import quantize_model

            print(json.dumps(quantize_model(args.model, args.out, args.root, args.frames,
                                            args.every, args.limit), indent=2))
            return 0
        return cmd_export(args)
    except DataError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
