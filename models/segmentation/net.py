"""The segmentation network: a Fast-SCNN (Poudel et al. 2019) cut down for a 240x320 input, with skips at 1/4
and 1/2 scale so that thin classes (poles, signs) survive. Training-time only: the service runs the ONNX export."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


def conv_bn(cin: int, cout: int, k: int = 3, stride: int = 1, groups: int = 1, relu: bool = True) -> nn.Sequential:
    layers: list[nn.Module] = [
        nn.Conv2d(cin, cout, k, stride, k // 2, groups=groups, bias=False),
        nn.BatchNorm2d(cout),
    ]
    if relu:
        layers.append(nn.ReLU(inplace=True))
    return nn.Sequential(*layers)


def ds_conv(cin: int, cout: int, stride: int = 1) -> nn.Sequential:
    """Depthwise-separable 3x3 convolution."""
    return nn.Sequential(conv_bn(cin, cin, 3, stride, groups=cin), conv_bn(cin, cout, 1))


class Bottleneck(nn.Module):
    """MobileNetV2 inverted residual."""

    def __init__(self, cin: int, cout: int, stride: int, expand: int = 6) -> None:
        super().__init__()
        mid = cin * expand
        self.body = nn.Sequential(
            conv_bn(cin, mid, 1),
            conv_bn(mid, mid, 3, stride, groups=mid),
            conv_bn(mid, cout, 1, relu=False),
        )
        self.residual = stride == 1 and cin == cout

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.body(x)
        return x + y if self.residual else y


def stage(cin: int, cout: int, blocks: int, stride: int) -> nn.Sequential:
    return nn.Sequential(Bottleneck(cin, cout, stride), *(Bottleneck(cout, cout, 1) for _ in range(blocks - 1)))


class PyramidPooling(nn.Module):
    # Pooled grids that divide the 8x10 map of a 240x320 input (ONNX needs whole pooling windows).
    def __init__(self, channels: int, bins: tuple[tuple[int, int], ...] = ((1, 1), (2, 2), (4, 5))) -> None:
        super().__init__()
        self.bins = bins
        self.reduce = nn.ModuleList(conv_bn(channels, channels // 4, 1) for _ in bins)
        self.out = conv_bn(channels + len(bins) * (channels // 4), channels, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        size = x.shape[2:]
        pooled = [
            F.interpolate(r(F.adaptive_avg_pool2d(x, b)), size=size, mode="bilinear", align_corners=False)
            for b, r in zip(self.bins, self.reduce, strict=True)
        ]
        return self.out(torch.cat([x, *pooled], dim=1))


class FastSCNN(nn.Module):
    """Input: N x 3 x H x W, RGB scaled to [0, 1] then normalised inside the graph. Output: N x classes x H x W
    logits (H, W multiples of 32); with `full_size` False, logits at 1/2 of the input (the export: upsampling 11
    channels and a softmax at full size cost onnxruntime more than the whole network)."""

    MEAN = (0.39, 0.41, 0.42)
    STD = (0.29, 0.30, 0.30)

    def __init__(self, classes: int = 11) -> None:
        super().__init__()
        self.full_size = True
        self.register_buffer("mean", torch.tensor(self.MEAN).view(1, 3, 1, 1))
        self.register_buffer("std", torch.tensor(self.STD).view(1, 3, 1, 1))
        self.down2 = conv_bn(3, 32, 3, 2)  # 1/2
        self.down4 = ds_conv(32, 48, 2)  # 1/4
        self.down8 = ds_conv(48, 64, 2)  # 1/8
        self.global_features = nn.Sequential(
            stage(64, 64, 3, 2),  # 1/16
            stage(64, 96, 3, 2),  # 1/32
            stage(96, 128, 3, 1),
            PyramidPooling(128),
        )
        self.fuse_low = conv_bn(64, 128, 1, relu=False)
        self.fuse_high = nn.Sequential(conv_bn(128, 128, 3, groups=128), conv_bn(128, 128, 1, relu=False))
        self.skip4 = conv_bn(48, 64, 1, relu=False)
        self.reduce8 = conv_bn(128, 64, 1, relu=False)
        self.head4 = nn.Sequential(ds_conv(64, 64), conv_bn(64, 32, 1, relu=False))
        self.skip2 = conv_bn(32, 32, 1, relu=False)
        self.head = nn.Sequential(ds_conv(32, 32), nn.Dropout2d(0.1), nn.Conv2d(32, classes, 1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        size = x.shape[2:]
        x = (x - self.mean) / self.std
        x2 = self.down2(x)
        x4 = self.down4(x2)
        x8 = self.down8(x4)
        g = self.global_features(x8)
        g = F.interpolate(g, size=x8.shape[2:], mode="bilinear", align_corners=False)
        f8 = F.relu(self.fuse_low(x8) + self.fuse_high(g))
        f8 = F.interpolate(self.reduce8(f8), size=x4.shape[2:], mode="bilinear", align_corners=False)
        f4 = F.relu(f8 + self.skip4(x4))
        f4 = F.interpolate(self.head4(f4), size=x2.shape[2:], mode="bilinear", align_corners=False)
        logits = self.head(F.relu(f4 + self.skip2(x2)))
        return F.interpolate(logits, size=size, mode="bilinear", align_corners=False) if self.full_size else logits
