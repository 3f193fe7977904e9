"""Training: hyper-parameters, the translator's trainer (MUNIT + LoG + domain discriminator),
the shared trainer base that the CycleGAN baseline also uses, and the training loop with
checkpoints, resumption and a wall-clock budget.

Per iteration (MUNIT ``train.py``): one discriminator update, then one generator update, then
the learning-rate schedulers step. Style codes for cross-domain translation are drawn from
N(0, I) at every step (both domains' prior is N(0, I): with one decoder, the target domain is
carried only by the style code, ambiguity 4).
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Callable

import torch
from torch import nn

from . import losses
from .data import DomainFrames
from .networks import (
    DAY,
    NIGHT,
    PatchDiscriminator,
    Translator,
    TranslatorConfig,
    init_weights,
)

#: Checkpoint format version (bump when the layout of ``checkpoint.pt`` changes).
CHECKPOINT_VERSION = 1


@dataclass
class TrainConfig:
    """Optimisation and loss settings. Defaults are the paper's (Appendix 6.1.2) and
    sRGB-TIR's ``tir2rgb_folder.yaml`` where the paper is silent or garbled."""

    resolution: tuple[int, int] = (400, 640)
    crop: tuple[int, int] | None = None
    # Keep only this top fraction of every raw frame's rows (data.preprocess step 0).
    top_crop: float | None = None
    batch: int = 1
    iterations: int = 60_000
    lr: float = 1e-4
    beta1: float = 0.5
    beta2: float = 0.999
    weight_decay: float = 1e-4
    lr_step: int = 100_000
    lr_gamma: float = 0.5
    # Translator losses (paper: 20 / 10 / 10 / 20 / 5; GAN 1; cycle optional, sRGB-TIR uses 5).
    gan_w: float = 1.0
    recon_x_w: float = 20.0
    recon_c_w: float = 10.0
    recon_s_w: float = 10.0
    log_w: float = 20.0
    domain_w: float = 5.0
    recon_cyc_w: float = 0.0
    # CycleGAN losses (Zhu et al. 2017: lambda 10, identity 0.5 · 10).
    cycle_w: float = 10.0
    identity_w: float = 5.0
    pool_size: int = 50
    # Discriminators.
    dis_dim: int = 64
    dis_n_layer: int = 4
    dis_scales: int = 1
    seed: int = 0

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "TrainConfig":
        known = {f.name for f in fields(cls)}
        kw = {k: v for k, v in d.items() if k in known}
        for key in ("resolution", "crop"):
            if kw.get(key) is not None:
                kw[key] = tuple(kw[key])
        return cls(**kw)


class BaseTrainer(nn.Module):
    """Holds the networks (as sub-modules), two Adam optimisers (generator side and
    discriminator side) and their StepLR schedulers. Subclasses set ``kind``, build their
    networks, call :meth:`setup_optim`, and implement ``dis_update`` / ``gen_update``."""

    kind = "base"

    def __init__(self, train_cfg: TrainConfig):
        super().__init__()
        self.train_cfg = train_cfg

    def setup_optim(self, gen_params, dis_params) -> None:
        c = self.train_cfg
        mk = lambda ps: torch.optim.Adam(  # noqa: E731
            [p for p in ps if p.requires_grad],
            lr=c.lr,
            betas=(c.beta1, c.beta2),
            weight_decay=c.weight_decay,
        )
        self.gen_opt = mk(gen_params)
        self.dis_opt = mk(dis_params)
        self.gen_sched = torch.optim.lr_scheduler.StepLR(self.gen_opt, c.lr_step, c.lr_gamma)
        self.dis_sched = torch.optim.lr_scheduler.StepLR(self.dis_opt, c.lr_step, c.lr_gamma)

    def step_schedulers(self) -> None:
        self.gen_sched.step()
        self.dis_sched.step()

    def model_config(self) -> dict:
        raise NotImplementedError

    def dis_update(self, x_night: torch.Tensor, x_day: torch.Tensor) -> dict[str, float]:
        raise NotImplementedError

    def gen_update(self, x_night: torch.Tensor, x_day: torch.Tensor) -> dict[str, float]:
        raise NotImplementedError

    def trainer_state(self) -> dict:
        return {
            "modules": self.state_dict(),
            "gen_opt": self.gen_opt.state_dict(),
            "dis_opt": self.dis_opt.state_dict(),
            "gen_sched": self.gen_sched.state_dict(),
            "dis_sched": self.dis_sched.state_dict(),
        }

    def load_trainer_state(self, st: dict) -> None:
        self.load_state_dict(st["modules"])
        self.gen_opt.load_state_dict(st["gen_opt"])
        self.dis_opt.load_state_dict(st["dis_opt"])
        self.gen_sched.load_state_dict(st["gen_sched"])
        self.dis_sched.load_state_dict(st["dis_sched"])


def _step(opt: torch.optim.Optimizer, loss: torch.Tensor) -> None:
    opt.zero_grad(set_to_none=True)
    loss.backward()
    opt.step()


class MunitTrainer(BaseTrainer):
    """The paper's translator: :class:`Translator` + a night and a day PatchGAN (LSGAN) + a
    2-class domain discriminator (PatchGAN trunk, 2 logits per patch).

    Generator loss (paper Eq. 6, both domains summed as in MUNIT):
    ``gan_w·(L_G(D_day(x_n→d)) + L_G(D_night(x_d→n)))
    + recon_x_w·(|x̂_n − x_n| + |x̂_d − x_d|) + recon_c_w·(|ĉ_n − c_n| + |ĉ_d − c_d|)
    + recon_s_w·(|ŝ_d − s_d| + |ŝ_n − s_n|) + log_w·(LoG(x̂_n, x_n) + LoG(x̂_d, x_d))
    + domain_w·(CE(D_dom(x_n→d), day) + CE(D_dom(x_d→n), night))
    [+ recon_cyc_w·(|x̃_n − x_n| + |x̃_d − x_d|)]`` where x̂ is the within-domain
    reconstruction ``G(E_c(x), E_s(x))``, x_n→d = ``G(c_n, s_d)`` with s_d ~ N(0, I), ĉ/ŝ are
    the re-encoded content/style of the translations and x̃ the cycle reconstructions.

    Discriminator loss: ``gan_w·(L_D(D_day; x_d, x_n→d) + L_D(D_night; x_n, x_d→n))
    + CE(D_dom(x_n), night) + CE(D_dom(x_d), day)`` (the domain classifier learns from real
    images only, ambiguity 6).
    """

    kind = "munit"

    def __init__(self, model_cfg: TranslatorConfig, train_cfg: TrainConfig):
        super().__init__(train_cfg)
        self.cfg = model_cfg
        c = train_cfg
        self.gen = Translator(model_cfg)
        mk_dis = lambda out_ch: PatchDiscriminator(  # noqa: E731
            model_cfg.channels, c.dis_dim, c.dis_n_layer, c.dis_scales, out_ch=out_ch
        )
        self.dis_night = mk_dis(1)
        self.dis_day = mk_dis(1)
        self.dis_domain = mk_dis(2)
        init_weights(self.gen, "kaiming")
        for d in (self.dis_night, self.dis_day, self.dis_domain):
            init_weights(d, "gaussian")
        self.setup_optim(
            self.gen.parameters(),
            list(self.dis_night.parameters())
            + list(self.dis_day.parameters())
            + list(self.dis_domain.parameters()),
        )

    def model_config(self) -> dict:
        return self.cfg.to_dict()

    def _random_styles(self, batch: int) -> tuple[torch.Tensor, torch.Tensor]:
        sd = self.cfg.style_dim
        return torch.randn(batch, sd, 1, 1), torch.randn(batch, sd, 1, 1)

    def dis_update(self, x_night: torch.Tensor, x_day: torch.Tensor) -> dict[str, float]:
        c = self.train_cfg
        s_n, s_d = self._random_styles(x_night.shape[0])
        with torch.no_grad():
            x_n2d = self.gen.decode(self.gen.encode_content(x_night), s_d)
            x_d2n = self.gen.decode(self.gen.encode_content(x_day), s_n)
        gan = losses.lsgan_d_loss(self.dis_day(x_day), self.dis_day(x_n2d)) + losses.lsgan_d_loss(
            self.dis_night(x_night), self.dis_night(x_d2n)
        )
        dom = losses.domain_ce(self.dis_domain(x_night), NIGHT) + losses.domain_ce(
            self.dis_domain(x_day), DAY
        )
        total = c.gan_w * gan + dom
        _step(self.dis_opt, total)
        return {"d_gan": gan.item(), "d_domain": dom.item()}

    def gen_update(self, x_night: torch.Tensor, x_day: torch.Tensor) -> dict[str, float]:
        c = self.train_cfg
        g = self.gen
        s_n, s_d = self._random_styles(x_night.shape[0])
        c_n, s_n_own = g.encode_content(x_night), g.encode_style(x_night, NIGHT)
        c_d, s_d_own = g.encode_content(x_day), g.encode_style(x_day, DAY)
        # Within-domain reconstruction.
        x_n_rec = g.decode(c_n, s_n_own)
        x_d_rec = g.decode(c_d, s_d_own)
        # Cross-domain translation with prior styles.
        x_n2d = g.decode(c_n, s_d)
        x_d2n = g.decode(c_d, s_n)
        # Re-encode.
        c_n_rec, s_d_rec = g.encode_content(x_n2d), g.encode_style(x_n2d, DAY)
        c_d_rec, s_n_rec = g.encode_content(x_d2n), g.encode_style(x_d2n, NIGHT)

        recon_x = losses.l1(x_n_rec, x_night) + losses.l1(x_d_rec, x_day)
        recon_c = losses.l1(c_n_rec, c_n) + losses.l1(c_d_rec, c_d)
        recon_s = losses.l1(s_d_rec, s_d) + losses.l1(s_n_rec, s_n)
        log = losses.log_loss(x_n_rec, x_night) + losses.log_loss(x_d_rec, x_day)
        gan = losses.lsgan_g_loss(self.dis_day(x_n2d)) + losses.lsgan_g_loss(self.dis_night(x_d2n))
        dom = losses.domain_ce(self.dis_domain(x_n2d), DAY) + losses.domain_ce(
            self.dis_domain(x_d2n), NIGHT
        )
        total = (
            c.gan_w * gan
            + c.recon_x_w * recon_x
            + c.recon_c_w * recon_c
            + c.recon_s_w * recon_s
            + c.log_w * log
            + c.domain_w * dom
        )
        out = {
            "g_total": 0.0,
            "g_gan": gan.item(),
            "recon_x": recon_x.item(),
            "recon_c": recon_c.item(),
            "recon_s": recon_s.item(),
            "log": log.item(),
            "g_domain": dom.item(),
        }
        if c.recon_cyc_w > 0:
            x_n_cyc = g.decode(c_n_rec, s_n_own)
            x_d_cyc = g.decode(c_d_rec, s_d_own)
            cyc = losses.l1(x_n_cyc, x_night) + losses.l1(x_d_cyc, x_day)
            total = total + c.recon_cyc_w * cyc
            out["recon_cyc"] = cyc.item()
        _step(self.gen_opt, total)
        out["g_total"] = total.item()
        return out


def build_trainer(kind: str, model_cfg: dict, train_cfg: TrainConfig) -> BaseTrainer:
    """A trainer of ``kind`` ``munit`` or ``cyclegan`` from a model-config dict."""
    if kind == "munit":
        return MunitTrainer(TranslatorConfig(**model_cfg), train_cfg)
    if kind == "cyclegan":
        from .cyclegan import CycleGanConfig, CycleGanTrainer

        return CycleGanTrainer(CycleGanConfig(**model_cfg), train_cfg)
    raise ValueError(f"unknown model kind {kind!r} (expected munit or cyclegan)")


def _atomic_torch_save(obj, path: Path) -> None:
    tmp = path.with_name(path.name + ".tmp")
    torch.save(obj, tmp)
    os.replace(tmp, path)


def _atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


@dataclass
class TrainState:
    """Where a run stands: iterations done and wall time spent so far (over all resumptions)."""

    iteration: int = 0
    elapsed_s: float = 0.0
    commands: list[str] = field(default_factory=list)


def save_checkpoint(path: Path, trainer: BaseTrainer, state: TrainState, gen: torch.Generator):
    _atomic_torch_save(
        {
            "version": CHECKPOINT_VERSION,
            "kind": trainer.kind,
            "model_config": trainer.model_config(),
            "train_config": trainer.train_cfg.to_dict(),
            "state": asdict(state),
            "trainer": trainer.trainer_state(),
            "sample_rng": gen.get_state(),
            "torch_rng": torch.get_rng_state(),
        },
        path,
    )


def load_checkpoint(path: str | os.PathLike) -> dict:
    """Load a ``checkpoint.pt`` written by :func:`train` (CPU tensors)."""
    ck = torch.load(path, map_location="cpu", weights_only=False)
    if ck.get("version") != CHECKPOINT_VERSION:
        raise ValueError(f"{path}: checkpoint version {ck.get('version')}, expected {CHECKPOINT_VERSION}")
    return ck


def trainer_from_checkpoint(ck: dict, train_cfg: TrainConfig | None = None) -> BaseTrainer:
    """Rebuild the trainer saved in ``ck`` (optionally with an updated ``train_cfg``, e.g. a
    larger iteration target when resuming) and restore networks, optimisers and schedulers."""
    cfg = train_cfg or TrainConfig.from_dict(ck["train_config"])
    trainer = build_trainer(ck["kind"], ck["model_config"], cfg)
    trainer.load_trainer_state(ck["trainer"])
    return trainer


def train(
    trainer: BaseTrainer,
    night: DomainFrames,
    day: DomainFrames,
    out_dir: str | os.PathLike,
    *,
    resume: dict | None = None,
    max_seconds: float | None = None,
    log_every: int = 50,
    checkpoint_every: int = 1000,
    command: str = "",
    on_log: Callable[[dict], None] | None = None,
) -> TrainState:
    """Run ``dis_update``/``gen_update`` until ``train_cfg.iterations`` (counted over all
    resumptions) or ``max_seconds`` of wall time in this call. Writes ``checkpoint.pt``
    (every ``checkpoint_every`` iterations and at the end), ``train_log.jsonl`` (mean losses
    and iterations/s every ``log_every`` iterations) and ``training_info.json``. ``resume`` is
    the checkpoint the trainer was restored from (:func:`trainer_from_checkpoint`): its
    iteration count, elapsed time and random-number states carry on."""
    cfg = trainer.train_cfg
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    gen = torch.Generator().manual_seed(cfg.seed)
    if resume is not None:
        state = TrainState(**resume["state"])
        gen.set_state(resume["sample_rng"])
        torch.set_rng_state(resume["torch_rng"])
    else:
        state = TrainState()
        torch.manual_seed(cfg.seed)
    if command:
        state.commands.append(command)
    trainer.train()
    ckpt = out / "checkpoint.pt"
    log_path = out / "train_log.jsonl"
    sums: dict[str, float] = {}
    n_in_window = 0
    t_call = time.perf_counter()
    t_window = t_call
    elapsed0 = state.elapsed_s
    with open(log_path, "a") as log_file:
        while state.iteration < cfg.iterations:
            if max_seconds is not None and time.perf_counter() - t_call >= max_seconds:
                break
            x_n = night.sample(cfg.batch, gen, cfg.crop)
            x_d = day.sample(cfg.batch, gen, cfg.crop)
            d_losses = trainer.dis_update(x_n, x_d)
            g_losses = trainer.gen_update(x_n, x_d)
            trainer.step_schedulers()
            state.iteration += 1
            state.elapsed_s = elapsed0 + time.perf_counter() - t_call
            for k, v in {**d_losses, **g_losses}.items():
                sums[k] = sums.get(k, 0.0) + v
            n_in_window += 1
            if state.iteration % log_every == 0 or state.iteration == cfg.iterations:
                now = time.perf_counter()
                rec = {"iteration": state.iteration, "it_per_s": n_in_window / (now - t_window)}
                rec.update({k: v / n_in_window for k, v in sums.items()})
                log_file.write(json.dumps(rec) + "\n")
                log_file.flush()
                if on_log is not None:
                    on_log(rec)
                sums, n_in_window, t_window = {}, 0, now
            if state.iteration % checkpoint_every == 0:
                save_checkpoint(ckpt, trainer, state, gen)
    save_checkpoint(ckpt, trainer, state, gen)
    info = {
        "kind": trainer.kind,
        "commands": state.commands,
        "iterations": state.iteration,
        "target_iterations": cfg.iterations,
        "training_time_s": round(state.elapsed_s, 1),
        "iterations_per_s": round(state.iteration / state.elapsed_s, 3) if state.elapsed_s else None,
        "resolution": list(cfg.resolution),
        "crop": list(cfg.crop) if cfg.crop else None,
        "threads": torch.get_num_threads(),
        "night_frames": len(night),
        "day_frames": len(day),
        "model_config": trainer.model_config(),
        "train_config": cfg.to_dict(),
        "parameters": sum(p.numel() for p in trainer.parameters()),
    }
    _atomic_write_text(out / "training_info.json", json.dumps(info, indent=2) + "\n")
    return state
