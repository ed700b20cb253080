#!/usr/bin/python3
"""The speed of wmfc against the same computation in plain PyTorch (Python).

    /usr/bin/python3 scripts/bench_reference.py train     [--threads N] [--batch 32] [--repeats 3]
    /usr/bin/python3 scripts/bench_reference.py tokenizer [--threads N] [--batch 32] [--repeats 2]
    /usr/bin/python3 scripts/bench_reference.py monitor   [--threads N] [--frames 100]
    /usr/bin/python3 scripts/bench_reference.py score     [--threads N] [--frames 100]
    /usr/bin/python3 scripts/bench_reference.py params
    /usr/bin/python3 scripts/bench_reference.py --compare [--threads 1 2] [--runs 3]

Each command mirrors one `wmfc bench` figure with untrained modules of the same architecture,
dtype (float32), memory order (channels-last activations) and tensor sizes (speed does not
depend on the weights):

  train      `wmfc bench train -c experiments/common.yaml`: one world-model training step on
             batch 32 at 256x144 (latents 16x9): the flat residual world model (width 48, depth 2,
             bottleneck_width 0, history 1, residual), decode through the frozen native decoder,
             the composite loss (L_rec + hinge + 0.5·(latent + perceptual + 0.1·centre), SSIM
             11x11 σ=1.5 on [0,1] images, perceptual: `tokenizer` backend, 1 stage, 1/2 scale),
             backward, AdamW (lr 1e-3, weight decay 1e-4). Parts timed as the C++ prints them.
  tokenizer  `wmfc bench models`: native tokenizer (Haar patching, widths [48,96,192], blocks
             [1,1,2], 16 latent channels) encode and decode of 32 frames at 256x144, no grad.
  monitor    the `monitor` line of `wmfc bench monitor --frames 100`: per frame, encode it, then
             per pair two world models of the WorldModelOptions defaults (width 64, depth 2,
             bottleneck 128 x 2 blocks, direct form) score latent_pred_error, latent_std over the
             last 8 latents, a JSON line per pair to /dev/null. Frames come from memory (the C++
             decodes them from a video file; that cost is in its figure only).
  score      `wmfc bench score -c experiments/common.yaml --frames 100`: PairScorer::score_video
             of a 100-frame video with the default metrics of calibration (all nine), the
             common.yaml world model and the float32 decoder, in batches of 32 pairs.
  params     parameter counts of every module, to check against `wmfc bench models`.

--compare runs `wmfc bench train|models|monitor|score` and the commands above in turn (C++, Python,
C++, Python, ...) at each thread count, `--runs` times, and prints one Markdown table of the
medians with the C++/Python ratios. The binary: $WMFC_BIN (default ./build/wmfc). Peak memory is
each process's ru_maxrss (os.wait4).

Needs Debian's python3-torch under /usr/bin/python3 (scripts/install_deps.sh --bench); standard
library, torch and numpy only. Results on stdout (one JSON line per command, the table for
--compare), diagnostics on stderr.
"""
import argparse
import json
import math
import os
import re
import resource
import statistics
import subprocess
import sys
import time

try:
    import numpy as np
    import torch
    import torch.nn as nn
    import torch.nn.functional as F
except ImportError as error:  # the `python3` first on PATH may not see Debian's packages
    sys.exit(
        f"bench_reference: {error}; run it with Debian's /usr/bin/python3 after "
        "scripts/install_deps.sh --bench"
    )

HAAR_LEVELS = 2
LATENT_CHANNELS = 16


def log(message):
    print(f"bench_reference: {message}", file=sys.stderr, flush=True)


def channels_last(x):
    return x.contiguous(memory_format=torch.channels_last) if x.dim() == 4 else x


# ---- models (models/blocks.*, models/world_model.*, models/native_tokenizer.*, models/haar.*) ----


def conv3x3(c_in, c_out):
    return nn.Conv2d(c_in, c_out, 3, padding=1)


class ResidualBlock(nn.Module):
    """y = x + conv2(silu(conv1(silu(x)))), conv2 scaled by 0.1 at initialisation."""

    def __init__(self, channels, init_scale=0.1):
        super().__init__()
        self.conv1 = conv3x3(channels, channels)
        self.conv2 = conv3x3(channels, channels)
        with torch.no_grad():
            self.conv2.weight.mul_(init_scale)
            self.conv2.bias.zero_()

    def forward(self, x):
        return x + self.conv2(F.silu(self.conv1(F.silu(x))))


def residual_blocks(count, channels):
    return nn.Sequential(*[ResidualBlock(channels) for _ in range(count)])


class WorldModel(nn.Module):
    """WorldModelImpl: conv_in → depth blocks [→ bottleneck at half resolution] → conv_out."""

    def __init__(self, width=64, depth=2, bottleneck_width=128, bottleneck_depth=2, residual=False,
                 latent_channels=LATENT_CHANNELS):
        super().__init__()
        self.residual = residual
        self.conv_in = conv3x3(latent_channels, width)
        self.blocks = residual_blocks(depth, width)
        self.has_bottleneck = bottleneck_width > 0
        if self.has_bottleneck:
            b = bottleneck_width
            self.down = nn.Conv2d(width, b, 3, stride=2, padding=1)
            self.bottleneck = residual_blocks(bottleneck_depth, b)
            self.context = nn.Linear(b, b)
            self.up = nn.Conv2d(b, width, 1)
            self.decoder = residual_blocks(depth, width)
            with torch.no_grad():
                self.context.weight.zero_()
                self.context.bias.zero_()
        self.conv_out = conv3x3(width, latent_channels)
        if residual:
            with torch.no_grad():
                self.conv_out.weight.zero_()
                self.conv_out.bias.zero_()

    def forward(self, z):  # z_t [B,C,h,w] → ẑ_{t+1}
        x = self.blocks(self.conv_in(channels_last(z)))
        if self.has_bottleneck:
            y = self.bottleneck(self.down(F.silu(x)))
            y = y + self.context(y.mean((2, 3)))[:, :, None, None]
            y = F.interpolate(F.silu(y), size=(x.size(2), x.size(3)), mode="nearest")
            x = self.decoder(x + self.up(y))
        f = self.conv_out(F.silu(x)).contiguous()
        return z + f if self.residual else f


def common_world_model():
    """experiments/common.yaml: width 48, depth 2, bottleneck_width 0, history 1, residual."""
    return WorldModel(width=48, depth=2, bottleneck_width=0, residual=True)


def haar_butterfly(a, b, c, d):
    s0, s1, s2, s3 = a + b, a - b, c + d, c - d
    return (s0 + s2) * 0.5, (s1 + s3) * 0.5, (s0 - s2) * 0.5, (s1 - s3) * 0.5


def haar_forward(x, levels=HAAR_LEVELS):
    """[B,C,H,W] → [B,C·4^levels,H/2^levels,W/2^levels]; channel c·4 + k per level (haar.cpp)."""
    for _ in range(levels):
        b, c, h, w = x.size(0), x.size(1), x.size(2) // 2, x.size(3) // 2
        v = x.reshape(b, c, h, 2, w, 2)
        out = haar_butterfly(v[:, :, :, 0, :, 0], v[:, :, :, 0, :, 1], v[:, :, :, 1, :, 0],
                             v[:, :, :, 1, :, 1])
        x = torch.stack(out, 2).reshape(b, 4 * c, h, w)
    return x


def haar_inverse(y, levels=HAAR_LEVELS):
    for _ in range(levels):
        b, c, h, w = y.size(0), y.size(1) // 4, y.size(2), y.size(3)
        v = y.reshape(b, c, 4, h, w)
        px = haar_butterfly(v[:, :, 0], v[:, :, 1], v[:, :, 2], v[:, :, 3])
        y = (torch.stack(px, 2).reshape(b, c, 2, 2, h, w).permute(0, 1, 4, 2, 5, 3)
             .reshape(b, c, 2 * h, 2 * w))
    return y


class NativeEncoder(nn.Module):
    def __init__(self, widths=(48, 96, 192), blocks=(1, 1, 2), latent_channels=LATENT_CHANNELS):
        super().__init__()
        patch = 3 << (2 * HAAR_LEVELS)
        self.conv_in = conv3x3(patch, widths[0])
        self.stages = nn.ModuleList(residual_blocks(n, w) for w, n in zip(widths, blocks))
        self.downsamples = nn.ModuleList(
            nn.Conv2d(widths[s], widths[s + 1], 2, stride=2) for s in range(len(widths) - 1))
        self.conv_out = conv3x3(widths[-1], latent_channels)

    def features(self, images, count):
        x = self.conv_in(channels_last(haar_forward(images)))
        out = []
        for s in range(count):
            if s > 0:
                x = self.downsamples[s - 1](x)
            x = self.stages[s](x)
            out.append(x)
        return out

    def forward(self, images):
        return self.conv_out(F.silu(self.features(images, len(self.stages))[-1])).contiguous()


class NativeDecoder(nn.Module):
    def __init__(self, widths=(48, 96, 192), blocks=(1, 1, 2), latent_channels=LATENT_CHANNELS):
        super().__init__()
        patch = 3 << (2 * HAAR_LEVELS)
        self.conv_in = conv3x3(latent_channels, widths[-1])
        self.stages = nn.ModuleList(residual_blocks(n, w) for w, n in zip(widths, blocks))
        # 1x1 convolution to 4x the channels + pixel shuffle (s+1 → s).
        self.upsamples = nn.ModuleList(
            nn.Conv2d(widths[s + 1], 4 * widths[s], 1) for s in range(len(widths) - 1))
        self.conv_out = conv3x3(widths[0], patch)

    def forward(self, latents):
        x = self.conv_in(channels_last(latents))
        for s in range(len(self.stages) - 1, -1, -1):
            x = self.stages[s](x)
            if s > 0:
                x = channels_last(F.pixel_shuffle(self.upsamples[s - 1](x), 2))
        return haar_inverse(self.conv_out(F.silu(x)).contiguous())


class NativeAutoencoder(nn.Module):
    def __init__(self):
        super().__init__()
        self.encoder = NativeEncoder()
        self.decoder = NativeDecoder()


def frozen_tokenizer():
    tokenizer = NativeAutoencoder()
    tokenizer.eval()
    for p in tokenizer.parameters():
        p.requires_grad_(False)
    return tokenizer


# ---- the composite loss (losses/composite.*, reconstruction.*, pixel_terms.*, perceptual.*) ----


def ssim_taps(sigma=1.5, truncate=3.5):
    radius = int(truncate * sigma + 0.5)
    taps = [math.exp(-0.5 * k * k / (sigma * sigma)) for k in range(-radius, radius + 1)]
    total = sum(taps)
    return torch.tensor([t / total for t in taps], dtype=torch.float32)


class CompositeLoss:
    """The defaults of LossOptions: mse 1, ssim 1, hinge with margin 0.01, cross 1, hybrid 0.5,
    latent 1, perceptual 1 (tokenizer backend, 1 stage, 1/2 scale), centre 0.1 on the middle
    50 % x 50 %. Values per sample ([B]); .mean() is what training minimises."""

    def __init__(self, encoder):
        self.encoder = encoder
        self.taps = ssim_taps()
        self.window = self.taps.numel()
        self.c1, self.c2 = 0.01 ** 2, 0.03 ** 2

    def filter(self, planes):
        """Valid separable Gaussian filtering of every channel of [B,K,H,W] (depthwise conv).
        Channels-last: PyTorch 1.13 runs this depthwise convolution through oneDNN then, and
        on a plain NCHW tensor through a generic kernel some 60 times slower on one thread."""
        k = planes.size(1)
        n = self.window
        planes = channels_last(planes)
        planes = F.conv2d(planes, self.taps.view(1, 1, 1, n).expand(k, 1, 1, n), groups=k)
        return F.conv2d(planes, self.taps.view(1, 1, n, 1).expand(k, 1, n, 1), groups=k)

    def pixel_terms(self, pred, targets, regions):
        """SSIM and MSE of pred against each target over each region ([top, left, h, w]) on
        images mapped [-1,1] → [0,1]: two lists (per target) of [B,R]. Each moment is filtered on
        its own: filtering them concatenated and slicing the result is 3-5x slower here, since
        autograd's slice backward fills and adds a full-size tensor per slice."""
        x = pred * 0.5 + 0.5
        mu_x = self.filter(x)
        var_x = self.filter(x * x) - mu_x * mu_x
        ssim, mse = [], []
        for target in targets:
            y = target * 0.5 + 0.5
            mu_y = self.filter(y)
            var_y = self.filter(y * y) - mu_y * mu_y
            cov = self.filter(x * y) - mu_x * mu_y
            s = ((2 * mu_x * mu_y + self.c1) * (2 * cov + self.c2)) / (
                (mu_x * mu_x + mu_y * mu_y + self.c1) * (var_x + var_y + self.c2))
            sq = (x - y).square()
            ssim_r, mse_r = [], []
            for top, left, h, w in regions:
                rows, cols = h - self.window + 1, w - self.window + 1
                ssim_r.append(s[:, :, top:top + rows, left:left + cols].mean((1, 2, 3)))
                mse_r.append(sq[:, :, top:top + h, left:left + w].mean((1, 2, 3)))
            ssim.append(torch.stack(ssim_r, 1))
            mse.append(torch.stack(mse_r, 1))
        return ssim, mse

    def perceptual(self, pred, target):
        """LPIPS-style distance on the encoder's first stage of 2x2-mean-pooled frames."""
        with torch.no_grad():
            b = self.encoder.features(F.avg_pool2d(target, 2), 1)
        a = self.encoder.features(F.avg_pool2d(pred, 2), 1)
        total = 0
        for fa, fb in zip(a, b):
            d = (F.normalize(fa, p=2, dim=1, eps=1e-10) - F.normalize(fb, p=2, dim=1, eps=1e-10))
            total = total + d.square().sum(1).mean((1, 2))
        return total

    def __call__(self, pred, next_frame, current_frame, pred_latent, next_latent):
        h, w = pred.size(2), pred.size(3)
        ch, cw = int(round(0.5 * h)), int(round(0.5 * w))
        regions = [(0, 0, h, w), ((h - ch) // 2, (w - cw) // 2, ch, cw)]
        ssim, mse = self.pixel_terms(pred, [next_frame, current_frame], regions)
        loss_next = mse[0] + (1 - ssim[0])  # [B, region]
        loss_current = mse[1] + (1 - ssim[1])
        rec = loss_next[:, 0]
        centre = loss_next[:, 1]
        cross = torch.relu(rec - loss_current[:, 0] + 0.01)
        latent = (pred_latent - next_latent).square().reshape(pred.size(0), -1).mean(1)
        perceptual = self.perceptual(pred, next_frame)
        hyb = latent + perceptual + 0.1 * centre
        return rec + cross + 0.5 * hyb


# ---- measurements -------------------------------------------------------------------------------


def peak_mib():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def time_calls(repeats, call):
    """One untimed warm-up call, then `repeats` timed ones: best and median ms (bench/measure.h)."""
    call()
    wall = []
    for _ in range(repeats):
        start = time.perf_counter()
        call()
        wall.append(1e3 * (time.perf_counter() - start))
    wall.sort()
    return wall[0], wall[len(wall) // 2]


def upper_median(values):  # bench/measure.h upper_median: v[n/2] of the sorted values
    return sorted(values)[len(values) // 2]


def synthetic_training_batch(batch, height, width):
    z_t = torch.randn(batch, LATENT_CHANNELS, height // 16, width // 16)
    z_next = z_t + 0.1 * torch.randn_like(z_t)
    x_t = torch.rand(batch, 3, height, width) * 2 - 1
    x_next = (x_t.roll(2, 3) + 0.05 * torch.randn_like(x_t)).clamp(-1, 1)
    return z_t, z_next, x_t, x_next


def bench_train(args):
    torch.manual_seed(0)
    tokenizer = frozen_tokenizer()
    model = common_world_model()
    loss = CompositeLoss(tokenizer.encoder)
    optimizer = torch.optim.AdamW(model.parameters(), lr=1e-3, weight_decay=1e-4)
    width, height = args.width, args.height
    z_t, z_next, x_t, x_next = synthetic_training_batch(args.batch, height, width)
    order = ["world model forward", "decode (frozen tokenizer)", "loss forward", "backward",
             "optimizer step"]
    parts = {name: [] for name in order}

    def step(record):
        t = time.perf_counter()
        predicted = model(z_t)
        forward = time.perf_counter() - t
        t = time.perf_counter()
        frame = tokenizer.decoder(predicted)
        decode = time.perf_counter() - t
        t = time.perf_counter()
        total = loss(frame, x_next, x_t, predicted, z_next).mean()
        loss_forward = time.perf_counter() - t
        t = time.perf_counter()
        optimizer.zero_grad()
        total.backward()
        backward = time.perf_counter() - t
        t = time.perf_counter()
        optimizer.step()
        optimize = time.perf_counter() - t
        if record:
            for name, s in zip(order, (forward, decode, loss_forward, backward, optimize)):
                parts[name].append(1e3 * s)

    step(False)
    for _ in range(args.repeats):
        step(True)
    medians = {name: upper_median(v) for name, v in parts.items()}
    step_ms = sum(medians.values())
    if args.profile:
        with torch.autograd.profiler.profile() as prof:
            step(False)
        print(prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=20),
              file=sys.stderr)
    return {"figure": "train", "threads": torch.get_num_threads(), "batch": args.batch,
            "parts_ms": medians, "step_ms": step_ms,
            "pairs_per_s": 1e3 * args.batch / step_ms, "peak_mib": peak_mib()}


def bench_tokenizer(args):
    torch.manual_seed(0)
    tokenizer = frozen_tokenizer()
    images = torch.rand(args.batch, 3, args.height, args.width) * 2 - 1
    with torch.no_grad():
        latents = tokenizer.encoder(images)
        enc = time_calls(args.repeats, lambda: tokenizer.encoder(images))
        dec = time_calls(args.repeats, lambda: tokenizer.decoder(latents))
    fps = lambda ms: 1e3 * args.batch / ms  # noqa: E731
    return {"figure": "tokenizer", "threads": torch.get_num_threads(), "batch": args.batch,
            "encode_frames_per_s": fps(enc[0]), "encode_median_frames_per_s": fps(enc[1]),
            "decode_frames_per_s": fps(dec[0]), "decode_median_frames_per_s": fps(dec[1]),
            "peak_mib": peak_mib()}


def synthetic_frames(n, width, height):
    """bench/monitor.h synthetic_frames: a moving gradient, uniform noise in [0,16), BGR uint8."""
    rng = np.random.default_rng(0)
    x = np.arange(width)[None, :]
    y = np.arange(height)[:, None]
    frames = []
    for t in range(n):
        f = np.empty((height, width, 3), np.uint8)
        f[..., 0] = (x + 3 * t) % 256
        f[..., 1] = np.broadcast_to((y + t) % 256, (height, width))
        f[..., 2] = (x + y) % 256
        noise = rng.integers(0, 16, size=f.shape, dtype=np.uint8)
        frames.append(np.minimum(f.astype(np.int16) + noise, 255).astype(np.uint8))
    return frames


def frame_to_unit(frame):
    """BGR HxWx3 uint8 → RGB [1,3,H,W] in [-1,1] (frames_to_bytes, bytes_to_unit)."""
    rgb = torch.from_numpy(frame).flip(2).permute(2, 0, 1).contiguous()
    return rgb.unsqueeze(0).to(torch.float32).div(127.5).sub(1.0)


def bench_monitor(args):
    torch.manual_seed(0)
    tokenizer = frozen_tokenizer()
    models = [WorldModel(width=args.world_width, depth=args.world_depth).eval() for _ in range(2)]
    frames = synthetic_frames(args.frames, args.width, args.height)
    window = 8
    latencies = []
    with open(os.devnull, "w") as sink, torch.no_grad():
        kept = []
        start = time.perf_counter()
        for index, frame in enumerate(frames):
            arrival = time.perf_counter()
            kept.append(tokenizer.encoder(frame_to_unit(frame)).squeeze(0))
            kept = kept[-(window + 1):]
            if len(kept) < 2:
                continue
            z = torch.stack(kept)
            n = min(window, z.size(0))
            latent_std = z[-n:].reshape(n, -1).double().std(0, unbiased=False).mean().item()
            scores = [(m(z[-2:-1]) - z[-1:]).square().mean().item() for m in models]
            line = {"pair": index - 1, "frame": index, "score_success": scores[0],
                    "score_failure": scores[1], "latent_std": latent_std, "state": "pending",
                    "latency_ms": 1e3 * (time.perf_counter() - arrival)}
            sink.write(json.dumps(line) + "\n")
            latencies.append(1e3 * (time.perf_counter() - arrival))
        seconds = time.perf_counter() - start
    pairs = len(frames) - 1
    return {"figure": "monitor", "threads": torch.get_num_threads(), "pairs": pairs,
            "seconds": seconds, "pairs_per_s": pairs / seconds,
            "latency_median_ms": statistics.median(latencies), "peak_mib": peak_mib()}


def ledoit_wolf(x):
    """Ledoit–Wolf shrinkage covariance of rows x [n,d] (scikit-learn's formula), float64."""
    n, d = x.shape
    xc = x - x.mean(0)
    emp = xc.T @ xc / n
    mu = torch.trace(emp) / d
    x2 = xc * xc
    beta = ((x2.T @ x2).sum() / n - (emp * emp).sum()) / n
    delta = ((emp - mu * torch.eye(d, dtype=x.dtype)) ** 2).sum()
    shrink = min(float(beta / delta), 1.0) if delta > 0 else 0.0
    return (1 - shrink) * emp + shrink * mu * torch.eye(d, dtype=x.dtype)


def fit_statistics(rows, pca_dims):
    """μ, a PCA basis of pca_dims dims and the Cholesky factor of the Ledoit–Wolf covariance of
    the projected rows (calibration/statistics.h)."""
    mean = rows.mean(0)
    centred = rows - mean
    basis = None
    if pca_dims and pca_dims < rows.size(1):
        _, _, v = torch.linalg.svd(centred, full_matrices=False)
        basis = v[:pca_dims].T.contiguous()
        centred = centred @ basis
    chol = torch.linalg.cholesky(ledoit_wolf(centred))
    return mean, basis, chol


def bench_score(args):
    """PairScorer::score_video with the nine default metrics, one video of `frames` frames."""
    torch.manual_seed(0)
    tokenizer = frozen_tokenizer()
    model = common_world_model().eval()
    loss = CompositeLoss(tokenizer.encoder)
    t = args.frames
    frames = torch.randint(0, 256, (t, 3, args.height, args.width), dtype=torch.uint8)
    latents = torch.randn(t, LATENT_CHANNELS, args.height // 16, args.width // 16)
    features = torch.rand(t, 7, dtype=torch.float64)  # frame statistics, computed at encode time
    dim = latents[0].numel()
    # Statistics fitted beforehand (on the training split in wmfc): 2000 latents, 2000 frames.
    latent_stats = fit_statistics(torch.randn(2000, dim, dtype=torch.float64), 64)
    frame_stats = fit_statistics(torch.randn(2000, 7, dtype=torch.float64), 0)

    def mahalanobis(rows, stats):
        mean, basis, chol = stats
        c = rows - mean
        if basis is not None:
            c = c @ basis
        w = torch.linalg.solve_triangular(chol, c.T, upper=False)
        return (w * w).sum(0)

    def score_video():
        out = {}
        pairs = t - 1
        z64 = latents.reshape(t, -1).double()
        stds = []
        for p in range(pairs):
            first = max(0, p + 2 - 8)
            stds.append(z64[first:p + 2].std(0, unbiased=False).mean().item())
        out["latent_std"] = stds
        with torch.no_grad():
            for t0 in range(0, pairs, 32):
                t1 = min(pairs, t0 + 32)
                z_now, z_next = latents[t0:t1], latents[t0 + 1:t1 + 1]
                predicted = model(z_now)
                current = frames[t0:t1].to(torch.float32).div(127.5).sub(1.0)
                following = frames[t0 + 1:t1 + 1].to(torch.float32).div(127.5).sub(1.0)
                frame = tokenizer.decoder(predicted)
                b = t1 - t0
                flat = z_next.reshape(b, -1).double()
                mean, basis, _ = latent_stats
                c = flat - mean
                residual = c - (c @ basis) @ basis.T
                scores = {
                    "reconstruction_error": (frame - following).square().reshape(b, -1).mean(1),
                    "latent_pred_error": (predicted - z_next).square().reshape(b, -1).mean(1),
                    "mahalanobis": mahalanobis(flat, latent_stats),
                    "pca_residual": residual.square().sum(1),
                    "l2_to_mean": c.norm(dim=1),
                    "cosine_to_mean": 1 - F.cosine_similarity(flat, mean[None], dim=1),
                    "training_loss": loss(frame, following, current, predicted, z_next),
                    "latent_pred_ratio": (
                        ((predicted - z_next).double().square().reshape(b, -1).mean(1) + 1e-8).log()
                        - ((z_now - z_next).double().square().reshape(b, -1).mean(1) + 1e-8).log()),
                    "frame_stats": mahalanobis(features[t0 + 1:t1 + 1], frame_stats),
                }
                for key, values in scores.items():
                    out.setdefault(key, []).extend(values.tolist())
        return out

    best, median = time_calls(args.repeats, score_video)
    pairs = t - 1
    return {"figure": "score", "threads": torch.get_num_threads(), "pairs": pairs,
            "pairs_per_s": 1e3 * pairs / best, "median_pairs_per_s": 1e3 * pairs / median,
            "peak_mib": peak_mib()}


def parameter_count(module):
    return sum(p.numel() for p in module.parameters())


def bench_params(_args):
    tokenizer = NativeAutoencoder()
    return {"figure": "params", "tokenizer": parameter_count(tokenizer),
            "tokenizer_encoder": parameter_count(tokenizer.encoder),
            "tokenizer_decoder": parameter_count(tokenizer.decoder),
            "world_model_common": parameter_count(common_world_model()),
            "world_model_monitor": parameter_count(WorldModel())}


# ---- --compare: both sides in turn, one table -------------------------------------------------


# Runs argv[1:] and reports its ru_maxrss (KiB) as the last line of stderr. A fresh interpreter
# forks it: Linux keeps the high-water mark of the image a child was forked from, so forking from
# this process (torch loaded, ~230 MiB) would count this process's memory into every figure.
LAUNCHER = r"""
import os, sys
pid = os.fork()
if pid == 0:
    try:
        os.execvp(sys.argv[1], sys.argv[1:])
    finally:
        os._exit(127)
_, status, usage = os.wait4(pid, 0)
sys.stderr.write("\nru_maxrss_kib %d\n" % usage.ru_maxrss)
sys.exit(os.waitstatus_to_exitcode(status))
"""


def run_measured(command, threads):
    """Runs `command` with `threads` OpenMP threads: (stdout, its peak resident memory in MiB)."""
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), MKL_NUM_THREADS=str(threads),
               OPENBLAS_NUM_THREADS=str(threads))
    log("running " + " ".join(command))
    done = subprocess.run([sys.executable, "-S", "-c", LAUNCHER] + command, env=env, text=True,
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    if done.returncode != 0:
        sys.stderr.write(done.stderr)
        sys.exit(f"bench_reference: {' '.join(command)} failed with exit code {done.returncode}")
    rss = re.findall(r"^ru_maxrss_kib (\d+)$", done.stderr, re.MULTILINE)
    return done.stdout, int(rss[-1]) / 1024.0


def number(pattern, text, what):
    m = re.search(pattern, text, re.MULTILINE)
    if not m:
        sys.exit(f"bench_reference: no {what} in the output of wmfc:\n{text}")
    return float(m.group(1))


def cxx_train(binary, threads, repeats):
    out, rss = run_measured([binary, "--threads", str(threads), "--log-level", "warn", "bench",
                             "train", "-c", "experiments/common.yaml", "--repeats", str(repeats)],
                            threads)
    parts = {}
    for name in ["world model forward", "decode (frozen tokenizer)", "loss forward", "backward",
                 "optimizer step"]:
        parts[name] = number(r"^\s+" + re.escape(name) + r"\s+([\d.]+)", out, name)
    return {"pairs_per_s": number(r"training step\s+[\d.]+\s+([\d.]+) pairs/s", out,
                                  "training step"), "parts_ms": parts, "peak_mib": rss}


def cxx_models(binary, threads, repeats):
    out, rss = run_measured([binary, "--threads", str(threads), "--log-level", "warn", "bench",
                             "models", "-c", "experiments/common.yaml", "--resolutions",
                             "256x144", "--repeats", str(repeats)], threads)
    return {"encode_frames_per_s": number(r"encode\s+256x144\s+([\d.]+) frames/s", out, "encode"),
            "decode_frames_per_s": number(r"decode\s+256x144\s+([\d.]+) frames/s", out, "decode"),
            "tokenizer_mparams": number(r"tokenizer native .*, ([\d.]+) M parameters", out,
                                        "tokenizer parameters"),
            "world_model_mparams": number(r"world_model\{.*\}, ([\d.]+) M parameters", out,
                                          "world model parameters"),
            "peak_mib": rss}


def cxx_monitor(binary, threads, frames):
    out, rss = run_measured([binary, "--threads", str(threads), "--log-level", "warn", "bench",
                             "monitor", "--frames", str(frames), "--clients", "1", "--requests",
                             "5", "--workers", "1"], threads)
    return {"pairs_per_s": number(r"^monitor .* = ([\d.]+) pairs/s", out, "monitor pairs/s"),
            "peak_mib": rss}


def cxx_score(binary, threads, frames, repeats):
    out, rss = run_measured([binary, "--threads", str(threads), "--log-level", "warn", "bench",
                             "score", "-c", "experiments/common.yaml", "--frames", str(frames),
                             "--repeats", str(repeats)], threads)
    return {"pairs_per_s": number(r"^score_video .* ([\d.]+) pairs/s", out, "score_video pairs/s"),
            "peak_mib": rss}


def python_side(figure, threads, extra):
    command = [sys.executable, os.path.abspath(__file__), figure, "--threads", str(threads)]
    out, rss = run_measured(command + extra, threads)
    result = json.loads(out.strip().splitlines()[-1])
    result["peak_mib"] = rss
    return result


def compare(args):
    binary = os.environ.get("WMFC_BIN", "./build/wmfc")
    if not os.access(binary, os.X_OK):
        sys.exit(f"bench_reference: no wmfc binary at {binary} (set WMFC_BIN)")
    params = bench_params(args)
    rows = {}  # (threads, figure) → {"cxx": [...], "py": [...]}
    checks = []

    def add(threads, figure, cxx, py, keys):
        """cxx[key] and py[key] (cxx None: no C++ figure) under `figure` with each key's label."""
        for key, label in keys:
            sides = rows.setdefault((threads, f"{figure}{label}"), {"cxx": [], "py": []})
            if cxx is not None:
                sides["cxx"].append(cxx[key])
            sides["py"].append(py[key])

    rate_and_memory = [("pairs_per_s", ", pairs/s"), ("peak_mib", ", peak MiB")]

    def train_figures(threads):
        c = cxx_train(binary, threads, args.train_repeats)
        p = python_side("train", threads, ["--repeats", str(args.train_repeats)])
        add(threads, "training step", c, p, rate_and_memory)
        add(threads, "  ", c["parts_ms"], p["parts_ms"],
            [(name, f"{name}, ms") for name in c["parts_ms"]])

    def tokenizer_figures(threads):
        c = cxx_models(binary, threads, args.tokenizer_repeats)
        p = python_side("tokenizer", threads, ["--repeats", str(args.tokenizer_repeats)])
        checks.append((c["tokenizer_mparams"], round(params["tokenizer"] / 1e6, 2),
                       c["world_model_mparams"], round(params["world_model_common"] / 1e6, 2)))
        add(threads, "tokenizer", c, p,
            [("encode_frames_per_s", " encode, frames/s"),
             ("decode_frames_per_s", " decode, frames/s"), ("peak_mib", ", peak MiB")])

    for run in range(args.runs):
        for threads in args.threads:
            log(f"run {run + 1}/{args.runs}, {threads} thread(s)")
            if "train" in args.figures:
                train_figures(threads)
            if "tokenizer" in args.figures:
                tokenizer_figures(threads)
            if "monitor" in args.figures:
                c = cxx_monitor(binary, threads, args.frames)
                p = python_side("monitor", threads, ["--frames", str(args.frames)])
                add(threads, "monitor scoring", c, p, rate_and_memory)
            if "score" in args.figures:
                c = cxx_score(binary, threads, args.frames, args.score_repeats)
                p = python_side("score", threads, ["--frames", str(args.frames), "--repeats",
                                                   str(args.score_repeats)])
                add(threads, "score_video (9 metrics)", c, p, rate_and_memory)

    for cxx_tok, py_tok, cxx_wm, py_wm in checks:
        if (cxx_tok, cxx_wm) != (py_tok, py_wm):
            sys.exit(f"bench_reference: parameter counts differ: C++ tokenizer {cxx_tok} M, "
                     f"world model {cxx_wm} M; Python {py_tok} M, {py_wm} M")
    if checks:
        print(f"Parameters: tokenizer {params['tokenizer']} ({checks[0][0]} M in wmfc bench "
              f"models), world model {params['world_model_common']} ({checks[0][2]} M), monitor "
              f"world model {params['world_model_monitor']}.")
    print(f"Medians of {args.runs} interleaved runs; ratio = C++ / Python for rates "
          "(higher: C++ faster), Python / C++ for ms and MiB (higher: C++ smaller).\n")
    print("| threads | figure | C++ (wmfc) | Python (PyTorch) | ratio |")
    print("|---|---|---:|---:|---:|")
    for (threads, figure), sides in rows.items():
        cxx = statistics.median(sides["cxx"]) if sides["cxx"] else None
        py = statistics.median(sides["py"])
        lower_is_better = figure.endswith(", ms") or figure.endswith("MiB")
        if cxx is None:
            ratio = "no C++ bench"
        else:
            ratio = f"{(py / cxx if lower_is_better else cxx / py):.2f}x"
        fmt = (lambda v: f"{v:.1f}") if lower_is_better else (lambda v: f"{v:.2f}")
        print(f"| {threads} | {figure} | {fmt(cxx) if cxx is not None else '-'} | {fmt(py)} "
              f"| {ratio} |")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("figure", nargs="?", choices=["train", "tokenizer", "monitor", "score",
                                                      "params"])
    parser.add_argument("--compare", action="store_true",
                        help="run wmfc ($WMFC_BIN, default ./build/wmfc) and Python in turn")
    parser.add_argument("--threads", type=int, nargs="+", default=None,
                        help="torch threads (one value; --compare: each value, default 1 2)")
    parser.add_argument("--batch", type=int, default=32, help="pairs per step / frames per call")
    parser.add_argument("--resolution", default="256x144", help="WIDTHxHEIGHT")
    parser.add_argument("--repeats", type=int, default=None,
                        help="timed calls after one warm-up (train 3, tokenizer 2, score 3)")
    parser.add_argument("--frames", type=int, default=100, help="frames of the video (monitor, "
                        "score)")
    parser.add_argument("--world-width", type=int, default=64, help="monitor world model width")
    parser.add_argument("--world-depth", type=int, default=2, help="monitor world model depth")
    parser.add_argument("--profile", action="store_true",
                        help="train: print the autograd profile of one step on stderr")
    parser.add_argument("--runs", type=int, default=3, help="--compare: interleaved runs")
    parser.add_argument("--train-repeats", type=int, default=3, help="--compare: train steps")
    parser.add_argument("--tokenizer-repeats", type=int, default=2,
                        help="--compare: tokenizer calls")
    parser.add_argument("--score-repeats", type=int, default=3, help="--compare: score calls")
    parser.add_argument("--figures", nargs="+", default=["train", "tokenizer", "monitor", "score"],
                        choices=["train", "tokenizer", "monitor", "score"],
                        help="--compare: the figures measured")
    args = parser.parse_args()
    try:
        args.width, args.height = (int(v) for v in args.resolution.split("x"))
    except ValueError:
        parser.error(f"--resolution: expected WIDTHxHEIGHT, got '{args.resolution}'")
    if args.compare:
        args.threads = args.threads or [1, 2]
        compare(args)
        return
    if args.figure is None:
        parser.error("name a figure or give --compare")
    threads = (args.threads or [1])[0]
    torch.set_num_threads(threads)
    if args.repeats is None:
        args.repeats = {"tokenizer": 2}.get(args.figure, 3)
    run = {"train": bench_train, "tokenizer": bench_tokenizer, "monitor": bench_monitor,
           "score": bench_score, "params": bench_params}[args.figure]
    print(json.dumps(run(args)), flush=True)


if __name__ == "__main__":
    main()
