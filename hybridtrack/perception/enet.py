"""ENet-SAD in PyTorch (training only: the runtime uses the exported ONNX model, see segmenter.py).

ENet (Paszke et al. 2016): an initial block, five stages of bottlenecks (regular, dilated,
asymmetric 5x1 + 1x5, downsampling with max-pool indices, upsampling with max-unpool), and a
full transposed convolution to the classes. ENet-SAD (Hou et al. 2019, the paper's network):
5 classes (background + 4 lane lines, CULane order left-left, left, right, right-right), a
lane-existence branch on the encoder output, and self attention distillation: the attention map
of each of the blocks E2, E3, E4 is trained to mimic the next one's.

The existence branch pools globally (mean over the image) instead of the original flatten + FC
on a fixed 36 x 100 map, so any input size works. The activation is ReLU by default instead of
ENet's PReLU: onnxruntime's PRelu kernel (and the layout reorders around it) took about 40 % of
the inference time on this CPU (32 vs 20 ms a frame, ``python tools/enet_activation_timing.py``);
``activation="prelu"`` builds the original. Shapes: input (B, 3, H, W) with H, W multiples of 8;
outputs (B, 5, H, W) logits, (B, 4) existence logits and, with ``attention=True``, the three
attention maps.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F  # noqa: N812 - the usual name
from torch import nn

N_CLASSES = 5  # background + 4 lane lines
N_LANES = 4


def _act(ch: int, kind: str) -> nn.Module:
    if kind not in ("relu", "prelu"):
        raise ValueError(f"activation must be 'relu' or 'prelu', got {kind!r}")
    return nn.PReLU(ch) if kind == "prelu" else nn.ReLU(inplace=True)


class InitialBlock(nn.Module):
    """3x3 conv with stride 2 (13 maps) beside a 2x2 max-pool of the input (3 maps): 16 maps."""

    def __init__(self, out_ch: int = 16, act: str = "relu"):
        super().__init__()
        self.conv = nn.Conv2d(3, out_ch - 3, 3, stride=2, padding=1, bias=False)
        self.pool = nn.MaxPool2d(2, 2)
        self.bn = nn.BatchNorm2d(out_ch)
        self.act = _act(out_ch, act)

    def forward(self, x):
        return self.act(self.bn(torch.cat([self.conv(x), self.pool(x)], dim=1)))


class Bottleneck(nn.Module):
    """Regular, dilated or asymmetric bottleneck with a residual connection."""

    def __init__(self, ch: int, kind: str = "regular", dilation: int = 1, dropout: float = 0.1, act: str = "relu"):
        super().__init__()
        mid = ch // 4
        if kind == "asymmetric":
            conv = nn.Sequential(nn.Conv2d(mid, mid, (5, 1), padding=(2, 0), bias=False),
                                 nn.Conv2d(mid, mid, (1, 5), padding=(0, 2), bias=False))
        else:
            conv = nn.Conv2d(mid, mid, 3, padding=dilation, dilation=dilation, bias=False)
        self.ext = nn.Sequential(
            nn.Conv2d(ch, mid, 1, bias=False), nn.BatchNorm2d(mid), _act(mid, act),
            conv, nn.BatchNorm2d(mid), _act(mid, act),
            nn.Conv2d(mid, ch, 1, bias=False), nn.BatchNorm2d(ch), nn.Dropout2d(dropout))
        self.act = _act(ch, act)

    def forward(self, x):
        return self.act(x + self.ext(x))


class DownBottleneck(nn.Module):
    """Halves the resolution: max-pool (indices kept for the decoder) + zero channels, beside a
    2x2 stride-2 convolution branch."""

    def __init__(self, in_ch: int, out_ch: int, dropout: float = 0.1, act: str = "relu"):
        super().__init__()
        mid = in_ch // 4
        self.pool = nn.MaxPool2d(2, 2, return_indices=True)
        self.ext = nn.Sequential(
            nn.Conv2d(in_ch, mid, 2, stride=2, bias=False), nn.BatchNorm2d(mid), _act(mid, act),
            nn.Conv2d(mid, mid, 3, padding=1, bias=False), nn.BatchNorm2d(mid), _act(mid, act),
            nn.Conv2d(mid, out_ch, 1, bias=False), nn.BatchNorm2d(out_ch), nn.Dropout2d(dropout))
        self.extra = out_ch - in_ch
        self.act = _act(out_ch, act)

    def forward(self, x):
        main, idx = self.pool(x)
        main = F.pad(main, (0, 0, 0, 0, 0, self.extra))  # zero channels
        return self.act(main + self.ext(x)), idx


class UpBottleneck(nn.Module):
    """Doubles the resolution: 1x1 conv + max-unpool with the encoder's indices, beside a
    transposed-convolution branch."""

    def __init__(self, in_ch: int, out_ch: int, dropout: float = 0.1, act: str = "relu"):
        super().__init__()
        mid = in_ch // 4
        self.main = nn.Sequential(nn.Conv2d(in_ch, out_ch, 1, bias=False), nn.BatchNorm2d(out_ch))
        self.unpool = nn.MaxUnpool2d(2, 2)
        self.ext = nn.Sequential(
            nn.Conv2d(in_ch, mid, 1, bias=False), nn.BatchNorm2d(mid), _act(mid, act),
            nn.ConvTranspose2d(mid, mid, 2, stride=2, bias=False), nn.BatchNorm2d(mid), _act(mid, act),
            nn.Conv2d(mid, out_ch, 1, bias=False), nn.BatchNorm2d(out_ch), nn.Dropout2d(dropout))
        self.act = _act(out_ch, act)

    def forward(self, x, idx):
        main = self.unpool(self.main(x), idx)  # exactly twice the size: inputs are multiples of 8
        return self.act(main + self.ext(x))


def _stage(ch: int, dropout: float, act: str) -> nn.ModuleList:
    """ENet stages 2 and 3: regular, dilated 2, asymmetric, dilated 4, regular, dilated 8,
    asymmetric, dilated 16."""
    spec = [("regular", 1), ("dilated", 2), ("asymmetric", 1), ("dilated", 4),
            ("regular", 1), ("dilated", 8), ("asymmetric", 1), ("dilated", 16)]
    return nn.ModuleList(Bottleneck(ch, k, d, dropout, act) for k, d in spec)


def attention_map(feat: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    """SAD attention: the channel mean of squared activations, resized, divided by its spatial
    mean (ReLU's activations are unbounded: unscaled, the softmax saturates to a few pixels and
    the distillation term swamps the segmentation loss), spatially softmaxed."""
    a = feat.pow(2).mean(dim=1, keepdim=True)
    a = F.interpolate(a, size=size, mode="bilinear", align_corners=False)
    b = a.shape[0]
    a = a.view(b, -1)
    a = a / (a.mean(dim=1, keepdim=True) + 1e-6)
    return F.softmax(a, dim=1).view(b, 1, *size)


class EnetSad(nn.Module):
    def __init__(self, width: int = 1, dropout: float = 0.1, activation: str = "relu"):
        """``width``: channel multiplier (1 = the original 16 / 64 / 128 channels)."""
        act = activation
        super().__init__()
        c1, c2, c3 = 16 * width, 64 * width, 128 * width
        self.initial = InitialBlock(c1, act)
        self.down1 = DownBottleneck(c1, c2, dropout / 10, act)
        self.stage1 = nn.Sequential(*(Bottleneck(c2, dropout=dropout / 10, act=act) for _ in range(4)))
        self.down2 = DownBottleneck(c2, c3, dropout, act)
        self.stage2 = _stage(c3, dropout, act)
        self.stage3 = _stage(c3, dropout, act)
        self.up4 = UpBottleneck(c3, c2, dropout, act)
        self.stage4 = nn.Sequential(Bottleneck(c2, dropout=dropout, act=act), Bottleneck(c2, dropout=dropout, act=act))
        self.up5 = UpBottleneck(c2, c1, dropout, act)
        self.stage5 = Bottleneck(c1, dropout=dropout, act=act)
        self.head = nn.ConvTranspose2d(c1, N_CLASSES, 2, stride=2)
        self.exist = nn.Sequential(nn.Linear(c3, 128), nn.ReLU(inplace=True), nn.Linear(128, N_LANES))

    def forward(self, x, attention: bool = False):
        h, w = x.shape[-2:]
        if h % 8 or w % 8:
            raise ValueError(f"input height and width must be multiples of 8, got {h} x {w}")
        x0 = self.initial(x)
        x1, idx1 = self.down1(x0)
        x1 = self.stage1(x1)
        x2, idx2 = self.down2(x1)
        e2 = x2
        for m in self.stage2:
            e2 = m(e2)
        e3 = e2
        for m in self.stage3:
            e3 = m(e3)
        d4 = self.stage4(self.up4(e3, idx2))
        d5 = self.stage5(self.up5(d4, idx1))
        seg = self.head(d5)
        exist = self.exist(e3.mean(dim=(2, 3)))
        if not attention:
            return seg, exist
        size = tuple(e2.shape[-2:])
        maps = [attention_map(f, size) for f in (e2, e3, d4)]
        return seg, exist, maps


def sad_loss(maps: list[torch.Tensor]) -> torch.Tensor:
    """Each block's attention mimics the next block's (the target is not back-propagated)."""
    return sum(F.mse_loss(a, b.detach(), reduction="sum") / a.shape[0] for a, b in zip(maps[:-1], maps[1:],
                                                                                       strict=True))


def lane_loss(seg: torch.Tensor, exist: torch.Tensor, labels: torch.Tensor, present: torch.Tensor,
              background_weight: float = 0.4, exist_weight: float = 0.1) -> torch.Tensor:
    """Weighted cross entropy (background down-weighted, as in the ENet-SAD code) + existence BCE."""
    w = torch.ones(N_CLASSES, device=seg.device)
    w[0] = background_weight
    return F.cross_entropy(seg, labels, weight=w) + exist_weight * F.binary_cross_entropy_with_logits(exist, present)
