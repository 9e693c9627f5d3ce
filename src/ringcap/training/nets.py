"""Torch networks behind the shipped demo models, their ONNX wrappers, and the ViTPose-B architecture.

* :class:`TinyDetector` -- a CenterNet-style person detector at stride 8; :class:`YoloxContract` wraps it to emit
  YOLOX's raw export layout ``(1, N, 6)``: grid-cell offsets, log sizes, sigmoid objectness (peaks only, 3x3 max
  pooling) and one class score (person, 1.0).
* :class:`TinyPose` -- a light top-down pose net (8x8/8 patch stem, 3-level encoder, FPN-style decoder to stride 8)
  trained on 2 CPU cores; :class:`PoseContract` upsamples its maps bilinearly to the ViTPose output:
  ``(N, 3, 256, 192)`` ImageNet-normalised RGB -> ``(N, 17, 64, 48)`` heatmaps in [0, 1].
* :class:`ViTPose` -- ViTPose-B (patch 16, embed 768, depth 12, heads 12) with the classic deconv head, for the
  contract test and the speed benchmark (random weights; official checkpoints load by ONNX path instead).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F


def conv_bn(cin: int, cout: int, k: int = 3, s: int = 1, groups: int = 1) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, k, s, k // 2 if k % 2 else 0, groups=groups, bias=False),
                         nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


class SepBlock(nn.Module):
    """Depthwise 3x3 + pointwise 1x1 with a residual (MobileNet-style, cheap on CPUs)."""

    def __init__(self, ch: int) -> None:
        super().__init__()
        self.dw = nn.Sequential(nn.Conv2d(ch, ch, 3, 1, 1, groups=ch, bias=False), nn.BatchNorm2d(ch))
        self.pw = nn.Sequential(nn.Conv2d(ch, ch, 1, bias=False), nn.BatchNorm2d(ch))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.relu(x + self.pw(F.relu(self.dw(x))))


def stage(cin: int, cout: int, blocks: int, stride: int = 2) -> nn.Sequential:
    return nn.Sequential(conv_bn(cin, cout, 3, stride), *[SepBlock(cout) for _ in range(blocks)])


class TinyPose(nn.Module):
    """(N, 3, 256, 192) normalised RGB -> (N, K, 32, 24) heatmap logits at stride 8 (see :class:`PoseContract`)."""

    def __init__(self, n_joints: int = 17, widths: tuple[int, ...] = (48, 96, 128)) -> None:
        super().__init__()
        w1, w2, w3 = widths
        self.stem = nn.Sequential(nn.Conv2d(3, w1, 8, 8, bias=False), nn.BatchNorm2d(w1), nn.ReLU(inplace=True),
                                  SepBlock(w1), SepBlock(w1))
        self.s2, self.s3 = stage(w1, w2, 3), stage(w2, w3, 3)
        self.lat2, self.lat1 = nn.Conv2d(w2, w3, 1), nn.Conv2d(w1, w3, 1)
        self.fuse2, self.fuse1 = SepBlock(w3), SepBlock(w3)
        self.head = nn.Conv2d(w3, n_joints, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        c1 = self.stem(x)
        c2 = self.s2(c1)
        c3 = self.s3(c2)
        p2 = self.fuse2(self.lat2(c2) + F.interpolate(c3, scale_factor=2.0, mode="nearest"))
        p1 = self.fuse1(self.lat1(c1) + F.interpolate(p2, scale_factor=2.0, mode="nearest"))
        return self.head(p1)


# TinyPose's stride-8 map pixel i lands on 64x48 pixel 2i + 0.5 after bilinear x2 (align_corners=False); its
# training targets sit at crop_px / 8 - 0.25 so that the exported 64x48 maps follow the stride-4 convention.
STRIDE8_TARGET_SHIFT = -0.25


class PoseContract(nn.Module):
    """Wrap :class:`TinyPose` to the ViTPose contract: (N, 3, 256, 192) -> (N, 17, 64, 48) heatmaps in [0, 1]."""

    def __init__(self, net: TinyPose) -> None:
        super().__init__()
        self.net = net

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.interpolate(torch.sigmoid(self.net(x)), scale_factor=2.0, mode="bilinear", align_corners=False)


class TinyDetector(nn.Module):
    """(1, 3, H, W) BGR 0..255 -> (1, 6, H/8, W/8): dx, dy (cell units), log w, log h (cells), obj logit, unused."""

    def __init__(self, widths: tuple[int, ...] = (24, 48, 96)) -> None:
        super().__init__()
        w1, w2, w3 = widths
        self.s1 = nn.Sequential(nn.Conv2d(3, w1, 4, 4, bias=False), nn.BatchNorm2d(w1), nn.ReLU(inplace=True))
        self.s2 = stage(w1, w2, 2)
        self.s3 = stage(w2, w3, 2)
        self.lat = nn.Conv2d(w2, w3, 1)
        self.fuse = nn.Sequential(SepBlock(w3), SepBlock(w3))
        self.head = nn.Conv2d(w3, 6, 1)
        bias = self.head.bias
        assert bias is not None  # a Conv2d has one unless built with bias=False
        nn.init.constant_(bias, 0.0)
        with torch.no_grad():
            bias[4] = -4.0  # start with low objectness (focal-loss prior)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = x / 255.0 - 0.5
        c2 = self.s2(self.s1(x))
        c3 = self.s3(c2)
        return self.head(self.fuse(self.lat(c2) + F.interpolate(c3, scale_factor=2.0, mode="nearest")))


class YoloxContract(nn.Module):
    """Wrap :class:`TinyDetector` to YOLOX's raw export layout: (1, 3, H, W) -> (1, H/8 * W/8, 6)."""

    def __init__(self, net: TinyDetector) -> None:
        super().__init__()
        self.net = net

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out = self.net(x)
        obj = torch.sigmoid(out[:, 4:5])
        peak = F.max_pool2d(obj, 3, 1, 1)
        obj = obj * (obj >= peak).to(obj.dtype)  # CenterNet peak picking inside the graph
        cls = torch.ones_like(obj)
        raw = torch.cat([out[:, 0:4], obj, cls], dim=1)
        return raw.flatten(2).permute(0, 2, 1)


# --- ViTPose-B -------------------------------------------------------------------------------------------------
class Attention(nn.Module):
    def __init__(self, dim: int, heads: int) -> None:
        super().__init__()
        self.heads = heads
        self.qkv = nn.Linear(dim, dim * 3, bias=True)
        self.proj = nn.Linear(dim, dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, n, c = x.shape
        qkv = self.qkv(x).reshape(b, n, 3, self.heads, c // self.heads).permute(2, 0, 3, 1, 4)
        q, k, v = qkv[0], qkv[1], qkv[2]
        attn = (q @ k.transpose(-2, -1)) * (c // self.heads) ** -0.5
        return self.proj((attn.softmax(dim=-1) @ v).transpose(1, 2).reshape(b, n, c))


class Block(nn.Module):
    def __init__(self, dim: int, heads: int, mlp_ratio: float = 4.0) -> None:
        super().__init__()
        self.norm1, self.norm2 = nn.LayerNorm(dim, eps=1e-6), nn.LayerNorm(dim, eps=1e-6)
        self.attn = Attention(dim, heads)
        hidden = int(dim * mlp_ratio)
        self.mlp = nn.Sequential(nn.Linear(dim, hidden), nn.GELU(), nn.Linear(hidden, dim))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = x + self.attn(self.norm1(x))
        return x + self.mlp(self.norm2(x))


class ViTPose(nn.Module):
    """ViTPose (Xu et al. 2022) backbone + classic head: (N, 3, 256, 192) -> (N, 17, 64, 48).

    As the official config ``ViTPose_base_coco_256x192``: patch 16 with padding 2 (16 x 12 tokens), absolute
    position embeddings, ``depth`` pre-norm blocks, final LayerNorm, two 4x4/2 deconvolutions (256 ch, BN, ReLU),
    1x1 conv to the joints.
    """

    def __init__(self, embed: int = 768, depth: int = 12, heads: int = 12, n_joints: int = 17,
                 input_hw: tuple[int, int] = (256, 192), patch: int = 16) -> None:
        super().__init__()
        self.patch_embed = nn.Conv2d(3, embed, patch, patch, padding=2)
        self.grid = (input_hw[0] // patch, input_hw[1] // patch)
        self.pos_embed = nn.Parameter(torch.randn(1, self.grid[0] * self.grid[1], embed) * 0.02)
        self.blocks = nn.ModuleList([Block(embed, heads) for _ in range(depth)])
        self.last_norm = nn.LayerNorm(embed, eps=1e-6)
        self.deconv = nn.Sequential(
            nn.ConvTranspose2d(embed, 256, 4, 2, 1, bias=False), nn.BatchNorm2d(256), nn.ReLU(inplace=True),
            nn.ConvTranspose2d(256, 256, 4, 2, 1, bias=False), nn.BatchNorm2d(256), nn.ReLU(inplace=True))
        self.final = nn.Conv2d(256, n_joints, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.patch_embed(x)
        b, c, h, w = x.shape
        x = x.flatten(2).transpose(1, 2) + self.pos_embed
        for blk in self.blocks:
            x = blk(x)
        x = self.last_norm(x).transpose(1, 2).reshape(b, c, h, w)
        return self.final(self.deconv(x))


def export_onnx(model: nn.Module, example: torch.Tensor, path: str | Path, output_name: str,
                dynamic_batch: bool = True) -> None:
    """Export ``model`` (eval mode) to ONNX opset 17 with input ``input`` and a dynamic batch axis."""
    model.eval()
    axes = {"input": {0: "batch"}, output_name: {0: "batch"}} if dynamic_batch else None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the TorchScript exporter's deprecation notice
        torch.onnx.export(model, (example,), str(path), input_names=["input"], output_names=[output_name],
                          dynamic_axes=axes, opset_version=17, dynamo=False)


def load_onnx_weights(net: nn.Module, path: str | Path) -> nn.Module:
    """Load a shipped ONNX export's initializers into ``net`` (the torch net it was exported from) -> ``net``.

    The TorchScript exporter folds each eval-mode BatchNorm into the convolution before it: those convolutions'
    weights come as unnamed initializers (``onnx::Conv_N``) in execution order, the others (convolutions with a
    bias and no BatchNorm) under their torch names. A folded convolution gets the folded kernel, its BatchNorm
    becomes the identity plus the folded bias (mean 0, variance 1 - eps, scale 1), so the eval-mode net reproduces
    the ONNX graph. Train such a net with its BatchNorms frozen (:func:`freeze_batchnorm`): batch statistics would
    renormalise the folded activations.
    """
    import onnx
    from onnx import numpy_helper

    graph = onnx.load(str(path)).graph
    init = {t.name: numpy_helper.to_array(t) for t in graph.initializer}
    folded = [(node.input[1], node.input[2] if len(node.input) > 2 else None) for node in graph.node
              if node.op_type == "Conv" and node.input[1] not in net.state_dict()
              and not node.input[1].startswith("net.")]
    modules = list(net.modules())
    pairs: list[tuple[nn.Conv2d, nn.BatchNorm2d]] = [
        (m, n) for m, n in zip(modules[:-1], modules[1:]) if isinstance(m, nn.Conv2d) and isinstance(n, nn.BatchNorm2d)]
    if len(pairs) != len(folded):
        raise ValueError(f"{path}: {len(folded)} folded convolutions in the graph, the net has {len(pairs)}")
    state = net.state_dict()
    with torch.no_grad():
        for name, value in init.items():  # named: convolutions without BatchNorm (prefix "net." of the wrapper)
            key = name.removeprefix("net.")
            if key in state:
                if tuple(state[key].shape) != value.shape:
                    raise ValueError(f"{path}: {name} has shape {value.shape}, the net {tuple(state[key].shape)}")
                state[key].copy_(torch.from_numpy(value.copy()))
        for (conv, bn), (w_name, b_name) in zip(pairs, folded):
            weight = init[w_name]
            if tuple(conv.weight.shape) != weight.shape:
                raise ValueError(f"{path}: {w_name} has shape {weight.shape}, the net {tuple(conv.weight.shape)}")
            conv.weight.copy_(torch.from_numpy(weight.copy()))
            bias = init[b_name] if b_name is not None else np.zeros(weight.shape[0], np.float32)
            bn.weight.fill_(1.0)
            bn.bias.copy_(torch.from_numpy(bias.copy()))
            bn.reset_running_stats()  # mean 0, variance 1
            bn.running_var.fill_(1.0 - bn.eps)  # type: ignore[union-attr]  # so that sqrt(var + eps) = 1
    return net


def freeze_batchnorm(net: nn.Module) -> nn.Module:
    """Put every BatchNorm of ``net`` in eval mode (running statistics kept, affine parameters still trained)."""
    for m in net.modules():
        if isinstance(m, nn.BatchNorm2d):
            m.eval()
    return net
