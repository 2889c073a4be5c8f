"""POLoNet: a 2D U-Net over the 10 cm scoring grid with height as channels.

Input ``[B, 15, 192, 192]``: one channel per 10 cm height layer, each voxel -1 if unobserved, else
p(v) (0 for free). Output ``[B, 2, 192, 192]``: the (normalised) exploration and exploitation sums
of POLo (eq. 3) at every cell. ``skip_connections=False`` is the paper's ablation.

The exact score of a cell depends on voxels up to the 10 m range (100 cells) away, so the encoder
goes down ``depth`` times (192 -> 12 for ``depth=4``) to give the bottleneck a receptive field
spanning the crop; skip connections carry the fine geometry (walls, doorways) back up.
"""

from __future__ import annotations

import torch
from torch import nn

from polo.errors import check_range


class _ConvBlock(nn.Sequential):
    """Two 3x3 convolutions, each followed by BatchNorm and ReLU."""

    def __init__(self, c_in: int, c_out: int):
        super().__init__(
            nn.Conv2d(c_in, c_out, 3, padding=1, bias=False),
            nn.BatchNorm2d(c_out),
            nn.ReLU(inplace=True),
            nn.Conv2d(c_out, c_out, 3, padding=1, bias=False),
            nn.BatchNorm2d(c_out),
            nn.ReLU(inplace=True),
        )


class PoloUNet(nn.Module):
    """U-Net mapping a POLoNet input crop to the two POLo sums.

    Args:
        in_channels: height layers of the input (15).
        out_channels: 2 (exploration, exploitation).
        base_channels: width of the first level; level ``i`` has ``base * 2**i`` (capped).
        depth: number of 2x down-samplings (the input side must be divisible by ``2**depth``).
        max_channels: cap on the width of the deeper levels (keeps the bottleneck cheap).
        skip_connections: concatenate encoder features into the decoder (False = ablation).
    """

    def __init__(
        self,
        *,
        in_channels: int,
        out_channels: int,
        base_channels: int,
        depth: int,
        max_channels: int,
        skip_connections: bool,
    ):
        super().__init__()
        check_range("model.in_channels", in_channels, 1)
        check_range("model.out_channels", out_channels, 1)
        check_range("model.base_channels", base_channels, 1)
        check_range("model.depth", depth, 1, 7)
        check_range("model.max_channels", max_channels, base_channels)
        #: the constructor's arguments (stored in checkpoints to rebuild the network)
        self.config = {"in_channels": int(in_channels), "out_channels": int(out_channels),
                       "base_channels": int(base_channels), "depth": int(depth),
                       "max_channels": int(max_channels),
                       "skip_connections": bool(skip_connections)}
        self.in_channels, self.out_channels = int(in_channels), int(out_channels)
        self.depth = int(depth)
        self.skip_connections = bool(skip_connections)
        widths = [min(base_channels * 2**i, max_channels) for i in range(depth + 1)]
        self.widths = widths

        self.stem = _ConvBlock(in_channels, widths[0])
        self.down = nn.ModuleList(
            nn.Sequential(nn.MaxPool2d(2), _ConvBlock(widths[i], widths[i + 1]))
            for i in range(depth)
        )
        self.up = nn.ModuleList(
            nn.ConvTranspose2d(widths[i + 1], widths[i], 2, stride=2)
            for i in reversed(range(depth))
        )
        self.dec = nn.ModuleList(
            _ConvBlock(widths[i] * (2 if skip_connections else 1), widths[i])
            for i in reversed(range(depth))
        )
        self.head = nn.Conv2d(widths[0], out_channels, 1)

    @property
    def divisor(self) -> int:
        return 2**self.depth

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.ndim != 4 or x.shape[1] != self.in_channels:
            raise ValueError(f"expected [B, {self.in_channels}, H, W], got {tuple(x.shape)}")
        if x.shape[-1] % self.divisor or x.shape[-2] % self.divisor:
            raise ValueError(f"H and W must be divisible by {self.divisor}, got {tuple(x.shape)}")
        feats = [self.stem(x)]
        for down in self.down:
            feats.append(down(feats[-1]))
        h = feats.pop()
        for up, dec in zip(self.up, self.dec, strict=True):
            h = up(h)
            skip = feats.pop()
            h = dec(torch.cat([h, skip], dim=1) if self.skip_connections else h)
        return self.head(h)
