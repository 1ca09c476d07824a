"""The controller ``inference_net``: the localization network of section 2.4."""

from __future__ import annotations

import torch

from coopt_core.controller import Controller
from coopt_core.errors import ConfigError

INPUT_TRANSFORMS = ("none", "log")


class MaxPoolGroups(torch.nn.Module):
    """Max over disjoint groups of ``k`` consecutive units."""

    def __init__(self, k: int) -> None:
        super().__init__()
        self.k = int(k)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x.view(x.shape[0], -1, self.k).amax(dim=-1)


class InferenceNet(Controller):
    """Blocks of fully connected layers with batch-norm and ReLU, each block followed by max-pooling.

    The paper's network: 6 blocks of 2 layers of 1024 units, max-pool over groups of 4 after each
    block, a final linear layer to ``(x, y)``.

    Args:
        in_dim: Number of measurements (channels C).
        out_dim: Output size (2: the location).
        blocks: Number of blocks.
        layers_per_block: Fully connected layers per block.
        width: Units of every hidden layer.
        pool: Group size of the max-pooling after each block (1 disables it).
        batchnorm: Batch-normalize every hidden layer.
        input_transform: ``"none"`` (raw powers, the paper) or ``"log"`` (``log(s + 1e-6)``).
    """

    def __init__(
        self,
        in_dim: int,
        out_dim: int = 2,
        blocks: int = 6,
        layers_per_block: int = 2,
        width: int = 1024,
        pool: int = 4,
        batchnorm: bool = True,
        input_transform: str = "none",
    ) -> None:
        for label, value in (("in_dim", in_dim), ("out_dim", out_dim), ("blocks", blocks),
                             ("layers_per_block", layers_per_block), ("width", width), ("pool", pool)):
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ConfigError(f"controller.{label} must be a positive integer; got {value!r}.")
        if width % pool:
            raise ConfigError(f"controller.width ({width}) must be a multiple of controller.pool ({pool}).")
        if input_transform not in INPUT_TRANSFORMS:
            raise ConfigError(
                f"controller.input_transform '{input_transform}' is unknown; valid options: 'none', 'log'."
            )
        super().__init__(in_dim=in_dim, out_dim=out_dim, blocks=blocks, layers_per_block=layers_per_block,
                         width=width, pool=pool, batchnorm=batchnorm, input_transform=input_transform)
        self.input_transform = input_transform
        layers: list[torch.nn.Module] = []
        dim = in_dim
        for _ in range(blocks):
            for _ in range(layers_per_block):
                layers.append(torch.nn.Linear(dim, width, bias=not batchnorm))
                if batchnorm:
                    layers.append(torch.nn.BatchNorm1d(width))
                layers.append(torch.nn.ReLU())
                dim = width
            if pool > 1:
                layers.append(MaxPoolGroups(pool))
                dim = width // pool
        self.body = torch.nn.Sequential(*layers)
        self.head = torch.nn.Linear(dim, out_dim)

    def forward(self, signals: torch.Tensor) -> torch.Tensor:
        """Location estimates ``(B, out_dim)`` from measurements ``(B, in_dim)``."""
        x = signals
        if self.input_transform == "log":
            x = torch.log(x + 1e-6)
        return self.head(self.body(x))

    def set_output_offset(self, offset: torch.Tensor) -> None:
        """Start the output layer's bias at ``offset`` (e.g. the map centre)."""
        with torch.no_grad():
            self.head.bias.copy_(torch.as_tensor(offset, dtype=self.head.bias.dtype))
