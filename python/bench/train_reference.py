"""A PyTorch (eager) reference of the shipped policy networks' training step, for timing the
candle trainer against: the same layers, widths and shapes as ``policy/src/nets`` (per-view
convolutional encoders with GroupNorm, SiLU and a spatial softmax; the proprioception MLP; the
transformer encoder and cross-attention denoiser, or Diffusion Policy's FiLM-conditioned 1-D
U-Net), and the same step: random crops of uint8 images, forward, noise-prediction loss at
random diffusion steps, backward, AdamW and the EMA update of every weight.

It times the arithmetic only: weights are freshly initialised and the data is synthetic, as in
``m4d bench``'s training figure. Needs ``torch`` (``scripts/setup_bench.sh`` installs it into
``.venv-bench``; ``make test`` does not need it).

    python python/bench/train_reference.py --config configs/m4diffuser-pick-place.json \\
        --batch 32 --threads 1 --steps 15
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import torch
from torch import Tensor, nn
from torch.nn import functional as F

#: Length of an ``ee_goal`` action (position, 6-D rotation, gripper, camera pan; policy/src/rotation.rs).
EE_GOAL_DIM = 11
#: Length of a ``joint_velocity`` action (base 3, arm 7, gripper, camera pan).
JOINT_VELOCITY_DIM = 12
#: Length of the proprioception (EE pose 7, camera angle, base pose 3, arm joints 7, gripper).
PROPRIO_DIM = 19


class Stage(nn.Module):
    """A stride-2 and a stride-1 3x3 convolution, each with GroupNorm and SiLU."""

    def __init__(self, inputs: int, outputs: int, groups: int):
        super().__init__()
        self.down = nn.Conv2d(inputs, outputs, 3, stride=2, padding=1)
        self.down_norm = nn.GroupNorm(groups, outputs)
        self.conv = nn.Conv2d(outputs, outputs, 3, padding=1)
        self.norm = nn.GroupNorm(groups, outputs)

    def forward(self, x: Tensor) -> Tensor:
        x = F.silu(self.down_norm(self.down(x)))
        return F.silu(self.norm(self.conv(x)))


class ViewEncoder(nn.Module):
    """Images in [0, 1] to features: conv stages, keypoint maps, spatial softmax, linear."""

    def __init__(self, channels: list[int], groups: int, keypoints: int, width: int):
        super().__init__()
        stages, inputs = [], 3
        for c in channels:
            stages.append(Stage(inputs, c, groups))
            inputs = c
        self.stages = nn.Sequential(*stages)
        self.keypoints = nn.Conv2d(inputs, keypoints, 1)
        self.out = nn.Linear(2 * keypoints, width)

    def forward(self, images: Tensor) -> Tensor:
        maps = self.keypoints(self.stages(images * 2.0 - 1.0))
        b, k, h, w = maps.shape
        attention = torch.softmax(maps.reshape(b, k, h * w), dim=-1).reshape(b, k, h, w)
        xs = (torch.arange(w, device=images.device) * 2.0 + 1.0) / w - 1.0
        ys = (torch.arange(h, device=images.device) * 2.0 + 1.0) / h - 1.0
        expected_x = (attention.sum(2) * xs).sum(-1)
        expected_y = (attention.sum(3) * ys).sum(-1)
        return self.out(torch.cat([expected_x, expected_y], 1))


class Attention(nn.Module):
    """Multi-head attention of queries over a memory."""

    def __init__(self, width: int, heads: int):
        super().__init__()
        self.q, self.k, self.v, self.out = (nn.Linear(width, width) for _ in range(4))
        self.heads = heads

    def split(self, x: Tensor) -> Tensor:
        b, n, w = x.shape
        return x.reshape(b, n, self.heads, w // self.heads).transpose(1, 2)

    def forward(self, x: Tensor, memory: Tensor) -> Tensor:
        b, n, w = x.shape
        q, k, v = self.split(self.q(x)), self.split(self.k(memory)), self.split(self.v(memory))
        weights = torch.softmax(q @ k.transpose(-2, -1) / math.sqrt(w // self.heads), dim=-1)
        return self.out((weights @ v).transpose(1, 2).reshape(b, n, w))


class Block(nn.Module):
    """Pre-norm block: self-attention, optional cross-attention, GELU feed-forward."""

    def __init__(self, width: int, heads: int, cross: bool):
        super().__init__()
        self.norm1 = nn.LayerNorm(width)
        self.attention = Attention(width, heads)
        self.cross = cross
        if cross:
            self.cross_norm, self.cross_attention = nn.LayerNorm(width), Attention(width, heads)
        self.norm2 = nn.LayerNorm(width)
        self.up, self.down = nn.Linear(width, 4 * width), nn.Linear(4 * width, width)

    def forward(self, x: Tensor, memory: Tensor | None = None) -> Tensor:
        h = self.norm1(x)
        x = x + self.attention(h, h)
        if self.cross and memory is not None:
            x = x + self.cross_attention(self.cross_norm(x), memory)
        return x + self.down(F.gelu(self.up(self.norm2(x)), approximate="tanh"))


class ObsEncoder(nn.Module):
    """Per step one token per view and one for the proprioception, with position embeddings,
    fused by transformer blocks when ``fuse``."""

    def __init__(self, c: dict, fuse: bool):
        super().__init__()
        w = c["width"]
        self.views = nn.ModuleList(ViewEncoder(c["encoder_channels"], c["groups"], c["keypoints"], w) for _ in c["views"])
        self.proprio_in, self.proprio_out = nn.Linear(c["proprio_dim"], w), nn.Linear(w, w)
        tokens = c["obs_steps"] * (len(c["views"]) + 1)
        self.position = nn.Parameter(torch.randn(1, tokens, w) * 0.02)
        self.blocks = nn.ModuleList(Block(w, c["heads"], False) for _ in range(c["encoder_layers"] if fuse else 0))
        self.norm = nn.LayerNorm(w)

    def forward(self, images: Tensor, proprio: Tensor) -> Tensor:
        b, t, v, ch, h, w = images.shape
        per_view = [enc(images[:, :, k].reshape(b * t, ch, h, w)).reshape(b, t, 1, -1) for k, enc in enumerate(self.views)]
        per_view.append(self.proprio_out(F.silu(self.proprio_in(proprio))).unsqueeze(2))
        tokens = torch.cat(per_view, 2)
        x = tokens.reshape(b, -1, tokens.shape[-1]) + self.position
        for block in self.blocks:
            x = block(x)
        return self.norm(x)


def sinusoidal(steps: Tensor, width: int) -> Tensor:
    """Sinusoidal features of diffusion steps."""
    half = width // 2
    scale = math.log(10_000.0) / (max(half, 2) - 1)
    frequencies = torch.exp(-torch.arange(half, device=steps.device) * scale)
    angles = steps[:, None] * frequencies[None, :]
    return torch.cat([angles.sin(), angles.cos()], 1)


class StepEmbedding(nn.Module):
    """Sinusoidal features, linear, SiLU, linear."""

    def __init__(self, width: int):
        super().__init__()
        self.first, self.second, self.width = nn.Linear(width, 4 * width), nn.Linear(4 * width, width), width

    def forward(self, steps: Tensor) -> Tensor:
        return self.second(F.silu(self.first(sinusoidal(steps, self.width))))


class CrossAttentionDenoiser(nn.Module):
    """M4Diffuser's denoiser: the noisy action tokens and a step token attend to the observation tokens."""

    def __init__(self, c: dict, action_dim: int):
        super().__init__()
        w = c["width"]
        self.action_in, self.step = nn.Linear(action_dim, w), StepEmbedding(w)
        self.position = nn.Parameter(torch.randn(1, c["horizon"] + 1, w) * 0.02)
        self.blocks = nn.ModuleList(Block(w, c["heads"], True) for _ in range(c["denoiser_layers"]))
        self.norm, self.action_out = nn.LayerNorm(w), nn.Linear(w, action_dim)

    def forward(self, noisy: Tensor, steps: Tensor, h: Tensor) -> Tensor:
        x = torch.cat([self.step(steps).unsqueeze(1), self.action_in(noisy)], 1) + self.position
        for block in self.blocks:
            x = block(x, h)
        return self.action_out(self.norm(x[:, 1:]))


class ConvBlock(nn.Module):
    """1-D convolution (kernel 5), GroupNorm, SiLU."""

    def __init__(self, inputs: int, outputs: int, groups: int):
        super().__init__()
        self.conv, self.norm = nn.Conv1d(inputs, outputs, 5, padding=2), nn.GroupNorm(groups, outputs)

    def forward(self, x: Tensor) -> Tensor:
        return F.silu(self.norm(self.conv(x)))


class ResidualBlock(nn.Module):
    """Two conv blocks with FiLM between them and a residual connection."""

    def __init__(self, inputs: int, outputs: int, cond: int, groups: int):
        super().__init__()
        self.first, self.second = ConvBlock(inputs, outputs, groups), ConvBlock(outputs, outputs, groups)
        self.film = nn.Linear(cond, 2 * outputs)
        self.skip = nn.Conv1d(inputs, outputs, 1) if inputs != outputs else nn.Identity()
        self.channels = outputs

    def forward(self, x: Tensor, cond: Tensor) -> Tensor:
        film = self.film(F.silu(cond)).unsqueeze(2)
        scale, bias = film[:, : self.channels], film[:, self.channels :]
        return self.second(self.first(x) * (scale + 1.0) + bias) + self.skip(x)


class ConditionalUnet1d(nn.Module):
    """Diffusion Policy's U-Net, with nearest-neighbour doubling and a convolution to upsample."""

    def __init__(self, c: dict, action_dim: int, global_cond: int):
        super().__init__()
        w, groups = c["width"], c["groups"]
        cond = global_cond + w
        levels = [w << level for level in range(c["denoiser_layers"])]
        self.step = StepEmbedding(w)
        self.down = nn.ModuleList()
        inputs = action_dim
        for level, channels in enumerate(levels):
            last = level + 1 == len(levels)
            sample = nn.Identity() if last else nn.Conv1d(channels, channels, 3, stride=2, padding=1)
            pair = [ResidualBlock(inputs, channels, cond, groups), ResidualBlock(channels, channels, cond, groups)]
            self.down.append(nn.ModuleList([*pair, sample]))
            inputs = channels
        top = levels[-1]
        self.middle = nn.ModuleList([ResidualBlock(top, top, cond, groups), ResidualBlock(top, top, cond, groups)])
        self.up = nn.ModuleList()
        for lower, upper in reversed(list(zip(levels, levels[1:], strict=False))):
            self.up.append(
                nn.ModuleList(
                    [
                        ResidualBlock(2 * upper, lower, cond, groups),
                        ResidualBlock(lower, lower, cond, groups),
                        nn.Conv1d(lower, lower, 3, padding=1),
                    ]
                )
            )
        self.out, self.final = ConvBlock(levels[0], levels[0], groups), nn.Conv1d(levels[0], action_dim, 1)

    def forward(self, noisy: Tensor, steps: Tensor, global_cond: Tensor) -> Tensor:
        cond = torch.cat([self.step(steps), global_cond], 1)
        x, skips = noisy.transpose(1, 2), []
        for a, b, sample in self.down:
            x = b(a(x, cond), cond)
            skips.append(x)
            x = sample(x)
        x = self.middle[1](self.middle[0](x, cond), cond)
        for a, b, sample in self.up:
            x = b(a(torch.cat([x, skips.pop()], 1), cond), cond)
            x = sample(x.repeat_interleave(2, dim=2))
        return self.final(self.out(x)).transpose(1, 2)


class DiffusionModel(nn.Module):
    """The observation encoder and denoiser of a config, with its squaredcos_cap_v2 schedule."""

    def __init__(self, c: dict):
        super().__init__()
        self.config = c
        self.action_dim = EE_GOAL_DIM if c["action_space"] == "ee_goal" else JOINT_VELOCITY_DIM
        transformer = c["network"] == "transformer"
        self.encoder = ObsEncoder(c, fuse=transformer)
        tokens = c["obs_steps"] * (len(c["views"]) + 1)
        if transformer:
            self.denoiser: nn.Module = CrossAttentionDenoiser(c, self.action_dim)
        else:
            self.denoiser = ConditionalUnet1d(c, self.action_dim, tokens * c["width"])
        steps = c["diffusion_steps"]
        f = [math.cos((t / steps + 0.008) / 1.008 * math.pi / 2) ** 2 for t in range(steps + 1)]
        betas = [min(1 - f[t + 1] / f[t], 0.999) for t in range(steps)]
        self.register_buffer("alphas_cumprod", torch.cumprod(1 - torch.tensor(betas, dtype=torch.float64), 0).float())

    def loss(self, images: Tensor, proprio: Tensor, actions: Tensor, steps: Tensor, noise: Tensor) -> Tensor:
        tokens = self.encoder(images, proprio)
        condition = tokens if self.config["network"] == "transformer" else tokens.flatten(1)
        ab = self.alphas_cumprod[steps][:, None, None]
        noisy = ab.sqrt() * actions + (1 - ab).sqrt() * noise
        return F.mse_loss(self.denoiser(noisy, steps.float(), condition), noise)


def ema_decay(step: int, inv_gamma: float = 1.0, power: float = 0.75, max_decay: float = 0.9999) -> float:
    """Diffusion Policy's EMA warm-up."""
    return 0.0 if step == 0 else min(max(1.0 - (1.0 + step / inv_gamma) ** -power, 0.0), max_decay)


def samples_per_second(config: dict, batch: int, steps: int, seed: int = 0) -> float:
    """Training samples per second of ``config`` at ``batch``, after one warm-up step."""
    torch.manual_seed(seed)
    c = config
    model = DiffusionModel(c)
    ema = [p.detach().clone() for p in model.parameters()]
    optimizer = torch.optim.AdamW(model.parameters(), lr=c["learning_rate"], weight_decay=c["weight_decay"])
    size, crop, views, t = c["image_size"], c["crop_size"], len(c["views"]), c["obs_steps"]
    # a synthetic dataset of 128 frames, as m4d bench's
    frames = torch.randint(0, 256, (128, views, 3, size, size), dtype=torch.uint8)
    proprio_frames = torch.rand(128, c["proprio_dim"]) * 2 - 1
    action_frames = torch.rand(128, model.action_dim) * 2 - 1

    def step(number: int) -> None:
        starts = torch.randint(0, 128 - max(t, c["horizon"]), (batch,))
        oy, ox = torch.randint(0, size - crop + 1, (2, batch))
        windows = zip(starts.tolist(), oy.tolist(), ox.tolist(), strict=True)
        images = torch.stack([frames[s : s + t, :, :, y : y + crop, x : x + crop] for s, y, x in windows]).float() / 255.0
        proprio = torch.stack([proprio_frames[s : s + t] for s in starts.tolist()])
        actions = torch.stack([action_frames[s : s + c["horizon"]] for s in starts.tolist()])
        diffusion_steps = torch.randint(0, c["diffusion_steps"], (batch,))
        loss = model.loss(images, proprio, actions, diffusion_steps, torch.randn_like(actions))
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        decay = ema_decay(number + 1)
        with torch.no_grad():
            torch._foreach_lerp_(ema, [p.detach() for p in model.parameters()], 1.0 - decay)

    step(0)
    start = time.perf_counter()
    for number in range(1, steps + 1):
        step(number)
    return steps * batch / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", type=Path, required=True, help="a policy config (configs/*.json)")
    parser.add_argument("--batch", type=int, default=32)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--steps", type=int, default=15, help="timed training steps after one warm-up step")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    # the fields a config may leave out, at the Rust defaults (policy/src/config.rs)
    config = {"proprio_dim": PROPRIO_DIM, **json.loads(args.config.read_text())}
    rate = samples_per_second(config, args.batch, args.steps)
    print(json.dumps({"config": args.config.name, "batch": args.batch, "threads": args.threads, "samples_per_second": rate}))


if __name__ == "__main__":
    main()
