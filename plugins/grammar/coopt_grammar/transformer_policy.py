"""The morphology-aware transformer actor-critic of N-LIMB (thesis sections 4.3 and 4.7).

One token per rigid body (grammar node) in depth-first order. Each token concatenates

- a geometry embedding: a two-layer MLP per capsule ``(p1, p2, radius)``, summed over the capsules;
- a joint embedding: a two-layer MLP per degree of freedom of the joint into the body (axis, limits,
  gear, damping, stiffness, armature, and the observed scaled position and velocity), summed;
- an inertia embedding: a two-layer MLP of ``(mass, centre of mass, principal inertia)``;
- a state embedding of the torso observation and the body's foot contact;

then a learned positional encoding is added and the tokens pass a transformer encoder with a key
padding mask. Terrain features (a three-layer MLP of the height samples, when ``terrain_dim > 0``)
are concatenated to every token after self-attention. The value is a three-layer MLP per token,
averaged over the real tokens; each action mean is a three-layer MLP of a token concatenated with
the embedding of one of its degrees of freedom. The action standard deviation is one learned,
state-independent scalar (per-index parameters mean nothing across morphologies).

Observations follow :mod:`coopt_robot.locomotion`: ``torso_dim`` torso entries, then
``(scaled position, 0.1 velocity)`` per actuated joint in actuator order, then one contact per foot;
padding beyond a design's own entries is ignored, so outputs for real DoFs do not depend on what else
is in the batch (tested). The design is recovered from the design features
(:meth:`GrammarDesignSpace.decode_features`), so the controller takes the same ``(obs, features)``
inputs as an MLP policy.

Devices: the module computes on the device of its inputs (the trainer moves it and its inputs to its
``device``); the per-design token data are built on the host once per design and copied to that
device per forward pass, and the design features are read back to the host to find the designs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import nn

from coopt_core.controller import Controller
from coopt_core.device import generator_device

GEOMS = 2  # capsules per body in the N-LIMB grammar (body + shoulder mount)
DOFS = 3  # hinges per joint (a ball joint is three)


def _mlp(sizes: list[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        layers.append(nn.Linear(a, b))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


@dataclass
class _Layout:
    """Static per-design token data (numpy, built once per design)."""

    tokens: int
    geom: np.ndarray  # (T, G, 7)
    geom_mask: np.ndarray  # (T, G)
    inertia: np.ndarray  # (T, 7)
    dof: np.ndarray  # (T, D, 9)
    dof_mask: np.ndarray  # (T, D)
    dof_obs: np.ndarray  # (T, D, 2) observation indices (-1: none)
    act_index: np.ndarray  # (T, D) action indices (-1: none)
    foot_obs: np.ndarray  # (T,) observation index of the foot contact (-1: none)
    obs_size: int
    act_size: int


def build_layout(space: Any, design: Any, torso_dim: int = 8) -> _Layout:
    """Token data of one design of an :class:`~coopt_grammar.space.ArticulatedGrammarSpace`."""
    from coopt_robot.inertia import link_inertial, principal

    graph = space.graph(design)
    robot = space.robot(design)
    links = {lk.name: lk for lk in robot.links()}
    act_of = {a.joint: k for k, a in enumerate(robot.actuators)}
    n_act = len(robot.actuators)
    foot_of = {f: k for k, f in enumerate(robot.feet)}
    nodes = graph.dfs()
    t = len(nodes)
    lay = _Layout(t, np.zeros((t, GEOMS, 7), np.float32), np.zeros((t, GEOMS), bool), np.zeros((t, 7), np.float32),
                  np.zeros((t, DOFS, 9), np.float32), np.zeros((t, DOFS), bool), -np.ones((t, DOFS, 2), np.int64),
                  -np.ones((t, DOFS), np.int64), -np.ones(t, np.int64), torso_dim + 2 * n_act + len(robot.feet), n_act)
    gears = {a.joint: a.gear for a in robot.actuators}
    for ti, node in enumerate(nodes):
        name = f"n{node.id}_{node.symbol.lower()}"
        link = links[name]
        for g, geom in enumerate(link.geoms[:GEOMS]):
            lay.geom[ti, g] = [*geom.fromto, geom.radius]
            lay.geom_mask[ti, g] = True
        mass, com, inertia = link_inertial(link)
        lay.inertia[ti] = [mass / 5.0, *com, *(principal(inertia)[0] * 10.0)]
        if node.edge is not None:
            base = f"n{node.id}_{node.edge.lower()}"
            joints = [j for j in robot.joints() if j.name == base or j.name.startswith(base + "_")]
            for d, j in enumerate(joints[:DOFS]):
                lo, hi = j.range or (-math.pi, math.pi)
                lay.dof[ti, d] = [*j.axis, lo, hi, gears[j.name] / 100.0, j.damping, j.stiffness / 10.0,
                                  j.armature * 100.0]
                lay.dof_mask[ti, d] = True
                a = act_of[j.name]
                lay.act_index[ti, d] = a
                lay.dof_obs[ti, d] = (torso_dim + 2 * a, torso_dim + 2 * a + 1)
        if name in foot_of:
            lay.foot_obs[ti] = torso_dim + 2 * n_act + foot_of[name]
    return lay


class _NoNormalizer(nn.Module):
    """Stands in for a running observation normalizer: per-index statistics mean nothing when the
    same padded index is a different joint in different designs (the locomotion observation is
    already scaled to about [-5, 5])."""

    def update(self, x: torch.Tensor, mask: torch.Tensor | None = None) -> None:
        """Ignore the batch."""

    def normalize(self, x: torch.Tensor, clip: float = 10.0) -> torch.Tensor:
        """Identity."""
        return x


class MorphologyTransformerPolicy(Controller):
    """Gaussian actor-critic over rigid-body tokens for designs of a graph grammar.

    Args:
        grammar: The space's grammar (built-in name or YAML path), to rebuild designs from features.
        obs_dim: Padded observation size.
        act_dim: Padded action size.
        feat_dim: Design-feature size (the space's ``feature_dim``).
        max_nodes: The space's ``max_nodes``.
        d_model: Transformer width (the thesis: 256).
        heads: Attention heads (the thesis: 4).
        layers: Self-attention layers (the thesis: 1).
        embed: Width of each of the four token embeddings.
        hidden: Width of the value and action decoders.
        terrain_dim: Number of terrain height samples in the observation (after the foot contacts);
            0 when the task has none.
        dropout: Dropout after the positional encoding (the thesis: 0.1).
        torso_dim: Torso observation entries at the start of the observation.
        max_tokens: Size of the positional table.
        log_std_init: Initial log standard deviation of the actions.
    """

    def __init__(
        self,
        grammar: str = "hexapod",
        obs_dim: int = 0,
        act_dim: int = 0,
        feat_dim: int = 0,
        max_nodes: int | None = None,
        d_model: int = 128,
        heads: int = 4,
        layers: int = 1,
        embed: int = 64,
        hidden: int = 128,
        terrain_dim: int = 0,
        dropout: float = 0.0,
        torso_dim: int = 8,
        max_tokens: int = 64,
        log_std_init: float = -0.5,
    ) -> None:
        super().__init__(grammar=str(grammar), obs_dim=int(obs_dim), act_dim=int(act_dim), feat_dim=int(feat_dim),
                         max_nodes=max_nodes, d_model=int(d_model), heads=int(heads), layers=int(layers),
                         embed=int(embed), hidden=int(hidden), terrain_dim=int(terrain_dim), dropout=float(dropout),
                         torso_dim=int(torso_dim), max_tokens=int(max_tokens), log_std_init=float(log_std_init))
        from coopt_grammar.space import ArticulatedGrammarSpace

        self.space = ArticulatedGrammarSpace(grammar, max_nodes=max_nodes, default=None)
        self.obs_dim, self.act_dim, self.feat_dim = int(obs_dim), int(act_dim), int(feat_dim)
        self.torso_dim, self.terrain_dim = int(torso_dim), int(terrain_dim)
        e = int(embed)
        self.geom_enc = _mlp([7, e, e])
        self.dof_enc = _mlp([9 + 2, e, e])
        self.inertia_enc = _mlp([7, e, e])
        self.state_enc = _mlp([self.torso_dim + 1, e, e])
        self.token_proj = nn.Linear(4 * e, d_model)
        self.pos_emb = nn.Embedding(int(max_tokens), d_model)
        self.drop = nn.Dropout(float(dropout))
        layer = nn.TransformerEncoderLayer(d_model, heads, dim_feedforward=2 * d_model, dropout=0.0, batch_first=True)
        self.encoder = nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)
        t = e if self.terrain_dim else 0
        self.terrain_enc = _mlp([self.terrain_dim, e, e, e]) if self.terrain_dim else None
        self.value_head = _mlp([d_model + t, hidden, hidden, 1])
        self.action_head = _mlp([d_model + t + e, hidden, hidden, 1])
        nn.init.zeros_(self.action_head[-1].bias)
        self.action_head[-1].weight.data.mul_(0.01)
        self.log_std = nn.Parameter(torch.full((1,), float(log_std_init)))
        self.obs_rms = _NoNormalizer()
        self._layouts: dict[tuple[str, ...], _Layout] = {}
        self._decoded: dict[bytes, Any] = {}

    # -- token assembly ----------------------------------------------------------------------
    def layout(self, design: Any) -> _Layout:
        """Cached :func:`build_layout` of a design."""
        key = tuple(design.preorder())
        if key not in self._layouts:
            self._layouts[key] = build_layout(self.space, design, self.torso_dim)
        return self._layouts[key]

    def _batch(self, obs: torch.Tensor, designs: list[Any]) -> dict[str, torch.Tensor]:
        # rows of a PPO minibatch repeat a few designs: stack each design's static data once
        dev = obs.device
        keys = [id(d) for d in designs]  # decode() returns one object per distinct design
        unique: dict[int, int] = {}
        inverse = torch.tensor([unique.setdefault(k, len(unique)) for k in keys], device=dev)
        lays_u = [self.layout(d) for d in {k: d for k, d in zip(keys, designs)}.values()]
        b, t = len(designs), max(lay.tokens for lay in lays_u)

        def stack(attr: str, fill: float | int) -> torch.Tensor:
            arrs = [getattr(lay, attr) for lay in lays_u]
            out = np.full((len(arrs), t, *arrs[0].shape[1:]), fill, dtype=arrs[0].dtype)
            for i, a in enumerate(arrs):
                out[i, : a.shape[0]] = a
            return torch.from_numpy(out).to(dev)[inverse]

        tokens = torch.tensor([lay.tokens for lay in lays_u], device=dev)
        tok_mask = torch.arange(t, device=dev)[None, :] < tokens[inverse][:, None]
        dof_obs = stack("dof_obs", -1)
        foot_obs = stack("foot_obs", -1)
        rows = torch.arange(b, device=dev)
        gathered = obs[rows[:, None, None, None], dof_obs.clamp_min(0)] * (dof_obs >= 0)
        foot = obs[rows[:, None], foot_obs.clamp_min(0)] * (foot_obs >= 0)
        terrain = None
        if self.terrain_dim:
            start = torch.tensor([lay.obs_size for lay in lays_u], device=dev)[inverse]
            idx = start[:, None] + torch.arange(self.terrain_dim, device=dev)[None]
            terrain = obs[rows[:, None], idx]
        return {
            "geom": stack("geom", 0.0), "geom_mask": stack("geom_mask", False), "inertia": stack("inertia", 0.0),
            "dof": torch.cat([stack("dof", 0.0), gathered.float()], -1), "dof_mask": stack("dof_mask", False),
            "act_index": stack("act_index", -1), "foot": foot.float(), "torso": obs[:, : self.torso_dim].float(),
            "tok_mask": tok_mask, "terrain": terrain,
        }

    # -- network -----------------------------------------------------------------------------
    def forward_designs(self, obs: torch.Tensor, designs: list[Any]) -> tuple[torch.Tensor, torch.Tensor]:
        """Action means ``(B, act_dim)`` (zero at padding) and values ``(B,)`` for raw padded observations."""
        x = self._batch(obs, designs)
        b, t = x["tok_mask"].shape
        dev = obs.device
        geom = (self.geom_enc(x["geom"]) * x["geom_mask"][..., None]).sum(-2)
        dof_e = self.dof_enc(x["dof"]) * x["dof_mask"][..., None]
        state = self.state_enc(torch.cat([x["torso"][:, None].expand(b, t, -1), x["foot"][..., None]], -1))
        tokens = torch.cat([geom, dof_e.sum(-2), self.inertia_enc(x["inertia"]), state], -1)
        h = self.drop(self.token_proj(tokens) + self.pos_emb(torch.arange(t, device=dev))[None])
        h = self.encoder(h, src_key_padding_mask=~x["tok_mask"])
        if self.terrain_enc is not None:
            h = torch.cat([h, self.terrain_enc(x["terrain"].float())[:, None].expand(b, t, -1)], -1)
        m = x["tok_mask"]
        # decoders run on real tokens and real degrees of freedom only
        per_token = torch.zeros(b, t, device=dev)
        per_token[m] = self.value_head(h[m]).squeeze(-1)
        value = per_token.sum(-1) / m.sum(-1)
        real = x["dof_mask"]
        dof_in = torch.cat([h[:, :, None].expand(b, t, DOFS, -1)[real], dof_e[real]], -1)
        act_dim = max(self.act_dim, int(x["act_index"].max()) + 1)
        rows = torch.arange(b, device=dev)[:, None, None].expand(b, t, DOFS)[real]
        mean = torch.zeros(b, act_dim, device=dev).index_put((rows, x["act_index"][real]),
                                                             self.action_head(dof_in).squeeze(-1))
        return mean, value

    def decode(self, feats: torch.Tensor) -> list[Any]:
        """Designs from their feature vectors (cached)."""
        out = []
        for f in feats.detach().cpu().numpy().astype(np.float32):
            key = f.tobytes()
            if key not in self._decoded:
                self._decoded[key] = self.space.decode_features(f)
            out.append(self._decoded[key])
        return out

    # the MLP policy's interface (coopt_rl.policy.GaussianMLPPolicy): inputs -> forward -> (mean, value)
    def inputs(self, obs: torch.Tensor, feats: torch.Tensor, obs_mask: torch.Tensor | None = None) -> torch.Tensor:
        """Raw observations (padding zeroed) and design features side by side."""
        x = obs * obs_mask if obs_mask is not None else obs
        return torch.cat([x, feats], dim=-1)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Action mean and value for network inputs ``x`` of shape ``(..., obs_dim + feat_dim)``."""
        lead = x.shape[:-1]
        flat = x.reshape(-1, x.shape[-1])
        split = flat.shape[1] - self.feat_dim
        mean, value = self.forward_designs(flat[:, :split], self.decode(flat[:, split:]))
        return mean.reshape(*lead, mean.shape[-1]), value.reshape(lead)

    def actor(self, x: torch.Tensor) -> torch.Tensor:
        """Action means for network inputs ``x``."""
        return self.forward(x)[0]

    def value(self, x: torch.Tensor) -> torch.Tensor:
        """State values for network inputs ``x``."""
        return self.forward(x)[1]

    def log_prob(self, mean: torch.Tensor, actions: torch.Tensor, act_mask: torch.Tensor) -> torch.Tensor:
        """Gaussian log-density of ``actions``, summed over real action entries."""
        log_std = self.log_std.expand_as(mean)
        z = (actions - mean) / log_std.exp()
        return ((-0.5 * z**2 - log_std - 0.5 * math.log(2 * math.pi)) * act_mask).sum(-1)

    def entropy(self, act_mask: torch.Tensor) -> torch.Tensor:
        """Entropy over real action entries, per sample."""
        return ((self.log_std + 0.5 * (1.0 + math.log(2 * math.pi))) * act_mask).sum(-1)

    @torch.no_grad()
    def act(self, obs: torch.Tensor, feats: torch.Tensor, obs_mask: torch.Tensor | None = None,
            deterministic: bool = True, generator: torch.Generator | None = None) -> torch.Tensor:
        """Actions in [-1, 1] (the mean when ``deterministic``), on the device of ``obs``; computed on the
        policy's device, with the noise drawn on the generator's."""
        dev = self.log_std.device
        mask = None if obs_mask is None else obs_mask.to(dev)
        mean, _ = self.forward(self.inputs(obs.to(dev), feats.to(dev), mask))
        if not deterministic:
            noise = torch.randn(mean.shape, generator=generator, device=generator_device(generator))
            mean = mean + self.log_std.exp() * noise.to(dev)
        return mean.clamp(-1.0, 1.0).to(obs.device)


def morphology_transformer_policy(obs_dim: int, act_dim: int, feat_dim: int, space: Any, task: Any,
                                  generator: torch.Generator | None = None, d_model: int = 128, heads: int = 4,
                                  layers: int = 1, embed: int = 64, hidden: int = 128,
                                  terrain_dim: int | None = None, dropout: float = 0.0, torso_dim: int = 8,
                                  max_tokens: int = 64,
                                  log_std_init: float = -0.5) -> MorphologyTransformerPolicy:
    """The ``morphology_transformer`` controller of an articulated grammar space (a
    :class:`~coopt_core.controller.PolicyFactory`; the other arguments are those of
    :class:`MorphologyTransformerPolicy`).

    Args:
        obs_dim: Padded observation size.
        act_dim: Padded action size.
        feat_dim: Design-feature size.
        space: An articulated grammar space (its grammar and ``max_nodes`` rebuild designs from features).
        task: The task: the transformer reads as many terrain samples as it observes.
        generator: Source of the initial weights (one seed is drawn from it).
        d_model: Transformer width.
        heads: Attention heads.
        layers: Self-attention layers.
        embed: Width of each token embedding.
        hidden: Width of the value and action decoders.
        terrain_dim: Terrain samples; None: as many as the task observes (its height scan), else
            it must equal that number.
        dropout: Dropout after the positional encoding.
        torso_dim: Torso observation entries.
        max_tokens: Size of the positional table.
        log_std_init: Initial action log-std.

    Raises:
        IncompatibleComponentsError: For a space that is not an articulated grammar space.
        ConfigError: For a ``terrain_dim`` that contradicts the task.
    """
    from coopt_core.errors import ConfigError, IncompatibleComponentsError
    from coopt_grammar.space import ArticulatedGrammarSpace

    if not isinstance(space, ArticulatedGrammarSpace):
        raise IncompatibleComponentsError(
            f"Controller 'morphology_transformer' needs an articulated graph-grammar space (e.g. hexapod_grammar); "
            f"'{getattr(space, 'name', space)}' is a {type(space).__name__}. Use '+controller=mlp' instead."
        )
    height_scan = bool(task.params.get("height_scan", False))
    n_scan = len(task.scan_points) if height_scan else 0
    if terrain_dim is not None and int(terrain_dim) != n_scan:
        raise ConfigError(
            f"Controller 'morphology_transformer': terrain_dim={terrain_dim} but the task observes {n_scan} terrain "
            f"heights (task.height_scan={height_scan}). Leave controller.terrain_dim unset (null) to follow the task, "
            f"or set it to {n_scan}."
        )
    src = space.grammar.source
    builtin = "coopt_grammar/grammars/" in src or not src.endswith((".yaml", ".yml"))
    seed = int(torch.randint(0, 2**31 - 1, (1,), generator=generator))
    with torch.random.fork_rng(devices=[]):  # initial weights from the run's generator only
        torch.manual_seed(seed)
        return MorphologyTransformerPolicy(
            space.grammar.name if builtin else src, obs_dim=obs_dim, act_dim=act_dim, feat_dim=feat_dim,
            max_nodes=space.counter.max_nodes, d_model=d_model, heads=heads, layers=layers, embed=embed,
            hidden=hidden, terrain_dim=n_scan, dropout=dropout, torso_dim=torso_dim, max_tokens=max_tokens,
            log_std_init=log_std_init)
