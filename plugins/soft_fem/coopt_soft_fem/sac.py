"""The ``sac`` trainer: soft actor-critic with the chapter-5 open-loop, design-conditioned policy.

Policy and twin Q networks see the design encoding plus the last 4 actions (the environment's
observation); actions are tanh-squashed Gaussians in [-1, 1] that the batch maps to pressures.
Entropy temperature is tuned toward ``-act_dim``; target networks are Polyak-averaged.
"""

from __future__ import annotations

import copy
from collections.abc import Iterator, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from torch import nn

from coopt_core.controller import Controller
from coopt_core.design_space import Design
from coopt_core.device import generator_device, resolve_device, to_device, to_numpy
from coopt_core.errors import ConfigError
from coopt_core.trainer import ControllerTrainer, TrainResult

if TYPE_CHECKING:
    import gymnasium as gym

    from coopt_core.run_context import RunContext


def mlp(inp: int, hidden: Sequence[int], out: int) -> nn.Sequential:
    """ReLU MLP."""
    layers: list[nn.Module] = []
    for h in hidden:
        layers += [nn.Linear(inp, h), nn.ReLU()]
        inp = h
    layers.append(nn.Linear(inp, out))
    return nn.Sequential(*layers)


class SACPolicy(Controller):
    """Tanh-Gaussian policy over ``[features, observation]``.

    Args:
        in_dim: Input size (32 design features + 12 past actions = 44 for the crawler).
        act_dim: Action size.
        hidden: Hidden layer sizes.
    """

    def __init__(self, in_dim: int, act_dim: int, hidden: Sequence[int] = (400, 200, 100)) -> None:
        super().__init__(in_dim=int(in_dim), act_dim=int(act_dim), hidden=[int(h) for h in hidden])
        self.net = mlp(in_dim, hidden, 2 * act_dim)
        self.act_dim = int(act_dim)

    def forward(self, x: torch.Tensor, deterministic: bool = False, generator: torch.Generator | None = None):
        """Return ``(action in [-1, 1], log-prob)``."""
        mu, log_std = self.net(x).chunk(2, dim=-1)
        log_std = log_std.clamp(-5.0, 2.0)
        std = log_std.exp()
        if deterministic:
            u = mu
        else:
            if generator is None:
                noise = torch.randn_like(mu)
            else:  # drawn on the generator's device (the CPU), so a seed acts the same on every device
                noise = torch.randn(mu.shape, generator=generator, device=generator_device(generator)).to(mu.device)
            u = mu + std * noise
        a = torch.tanh(u)
        logp = (-0.5 * ((u - mu) / std) ** 2 - log_std - 0.5 * np.log(2 * np.pi)).sum(-1)
        logp = logp - (2 * (np.log(2.0) - u - nn.functional.softplus(-2 * u))).sum(-1)
        return a, logp


class Replay:
    """A ring buffer of transitions (numpy, float32)."""

    def __init__(self, capacity: int, in_dim: int, act_dim: int) -> None:
        self.capacity, self.size, self.pos = int(capacity), 0, 0
        self.s = np.zeros((capacity, in_dim), np.float32)
        self.a = np.zeros((capacity, act_dim), np.float32)
        self.r = np.zeros(capacity, np.float32)
        self.s2 = np.zeros((capacity, in_dim), np.float32)
        self.d = np.zeros(capacity, np.float32)

    def add(self, s, a, r, s2, d) -> None:
        for i in range(len(s)):
            p = self.pos
            self.s[p], self.a[p], self.r[p], self.s2[p], self.d[p] = s[i], a[i], r[i], s2[i], d[i]
            self.pos = (p + 1) % self.capacity
            self.size = min(self.size + 1, self.capacity)

    def sample(self, n: int, rng: np.random.Generator, device: torch.device | None = None):
        """A minibatch of ``n`` transitions drawn with ``rng``, as tensors on ``device`` (default: the CPU)."""
        idx = rng.integers(0, self.size, size=n)
        device = device or torch.device("cpu")
        return tuple(to_device(x[idx], device) for x in (self.s, self.a, self.r, self.s2, self.d))

    def state(self) -> dict[str, Any]:
        n = self.size
        return {"size": n, "pos": self.pos, **{k: torch.as_tensor(getattr(self, k)[:n].copy())
                                                 for k in ("s", "a", "r", "s2", "d")}}

    def load(self, st: dict[str, Any]) -> None:
        n = int(st["size"])
        for k in ("s", "a", "r", "s2", "d"):
            getattr(self, k)[:n] = np.asarray(st[k])
        self.size, self.pos = n, int(st["pos"])


class SACTrainer(ControllerTrainer):
    """SAC on batches of designs (one episode per design per :meth:`train` call in the thesis).

    Randomness: exploration comes from the run's ``ctx.np_rng`` and ``ctx.torch_gen``; the initial
    weights and the actions sampled inside the updates from the trainer's own generator, seeded
    from ``ctx.torch_gen`` by :meth:`setup` and saved by :meth:`state_dict`. Torch's global
    generator is left as it was.

    Devices: the networks, the temperature and the updates live on ``device``; the replay buffer
    stays in host memory and each minibatch is copied to the device once. The weights are
    initialized on the CPU and moved, and the generators are CPU generators whose draws are moved,
    so a seed gives the same initial networks and the same random numbers on every device.

    Args:
        hidden: Hidden sizes of policy and Q networks.
        buffer_size: Replay capacity.
        batch_size: Minibatch size.
        gamma: Discount.
        policy_lr: Policy (and temperature) learning rate.
        q_lr: Q-network learning rate.
        tau: Target smoothing coefficient.
        learning_starts: Transitions collected with random actions before updates begin.
        updates_per_step: Gradient updates per environment timestep collected.
        init_alpha: Initial entropy temperature.
        threads: Torch threads (null: leave as set by the runner).
        device: Where the networks and updates live (``auto``, ``cpu``, ``cuda``, ``cuda:N``); None: the
            run's ``device`` (the CPU outside a run).
    """

    def __init__(self, hidden: Sequence[int] = (400, 200, 100), buffer_size: int = 100_000, batch_size: int = 512,
                 gamma: float = 0.95, policy_lr: float = 6e-4, q_lr: float = 2e-3, tau: float = 0.01,
                 learning_starts: int = 10_000, updates_per_step: float = 1.0, init_alpha: float = 0.1,
                 threads: int | None = None, device: str | None = None) -> None:
        if not 0 < gamma <= 1 or not 0 < tau <= 1:
            raise ConfigError(f"trainer.gamma and trainer.tau must lie in (0, 1]; got {gamma}, {tau}.")
        if batch_size < 1 or buffer_size < batch_size:
            raise ConfigError(f"trainer.buffer_size ({buffer_size}) must be >= trainer.batch_size ({batch_size}) >= 1.")
        self.hidden = [int(h) for h in hidden]
        self.buffer_size, self.batch_size = int(buffer_size), int(batch_size)
        self.gamma, self.policy_lr, self.q_lr, self.tau = float(gamma), float(policy_lr), float(q_lr), float(tau)
        self.learning_starts, self.updates_per_step = int(learning_starts), float(updates_per_step)
        self.init_alpha = float(init_alpha)
        self.threads = threads
        self.device = resolve_device(device)

    # -- setup ---------------------------------------------------------------------------------
    def _setup(self, ctx: RunContext) -> None:
        if self.threads:
            torch.set_num_threads(int(self.threads))
        probe = ctx.simulator.make_env(ctx.space, ctx.space.default(), ctx.task)
        self.obs_dim = int(np.prod(probe.observation_space.shape))
        self.act_dim = int(np.prod(probe.action_space.shape))
        probe.close()
        self.in_dim = ctx.space.feature_dim + self.obs_dim
        seed = int(torch.randint(0, 2**31 - 1, (1,), generator=ctx.torch_gen))
        # torch.nn draws initial weights from the global generator: seed it inside a fork (restored on
        # exit), and let the trainer's own generator go on from where the initialization left it
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            self.controller = SACPolicy(self.in_dim, self.act_dim, self.hidden)
            self.q1 = mlp(self.in_dim + self.act_dim, self.hidden, 1)
            self.q2 = mlp(self.in_dim + self.act_dim, self.hidden, 1)
            self.gen = torch.Generator()
            self.gen.set_state(torch.get_rng_state())
        for net in (self.controller, self.q1, self.q2):
            net.to(self.device)
        self.q1_t, self.q2_t = copy.deepcopy(self.q1), copy.deepcopy(self.q2)
        self.log_alpha = torch.tensor(float(np.log(self.init_alpha)), device=self.device, requires_grad=True)
        self.pi_opt = torch.optim.Adam(self.controller.parameters(), lr=self.policy_lr)
        self.q_opt = torch.optim.Adam([*self.q1.parameters(), *self.q2.parameters()], lr=self.q_lr)
        self.a_opt = torch.optim.Adam([self.log_alpha], lr=self.policy_lr)
        self.replay = Replay(self.buffer_size, self.in_dim, self.act_dim)
        self.total_steps = 0
        self.updates = 0

    # -- training ------------------------------------------------------------------------------
    def _inputs(self, feats: np.ndarray, obs: np.ndarray) -> np.ndarray:
        return np.concatenate([feats, obs[:, : self.obs_dim]], axis=1).astype(np.float32)

    def _act(self, feats: np.ndarray, obs: np.ndarray, deterministic: bool) -> np.ndarray:
        """Policy actions in [-1, 1] for rows of design features and observations (sampled from ``ctx.torch_gen``)."""
        x = to_device(self._inputs(feats, obs), self.device)
        with torch.no_grad():
            if deterministic:
                return to_numpy(self.controller(x, deterministic=True)[0])
            return to_numpy(self.controller(x, generator=self.ctx.torch_gen)[0])

    def _update(self) -> dict[str, float]:
        s, a, r, s2, d = self.replay.sample(self.batch_size, self.ctx.np_rng, self.device)
        alpha = self.log_alpha.exp().detach()
        with torch.no_grad():
            a2, logp2 = self.controller(s2, generator=self.gen)
            sa2 = torch.cat([s2, a2], 1)
            q_t = torch.min(self.q1_t(sa2), self.q2_t(sa2)).squeeze(-1) - alpha * logp2
            y = r + self.gamma * (1 - d) * q_t
        sa = torch.cat([s, a], 1)
        q_loss = ((self.q1(sa).squeeze(-1) - y) ** 2).mean() + ((self.q2(sa).squeeze(-1) - y) ** 2).mean()
        self.q_opt.zero_grad()
        q_loss.backward()
        self.q_opt.step()
        a_new, logp = self.controller(s, generator=self.gen)
        sa_new = torch.cat([s, a_new], 1)
        q_new = torch.min(self.q1(sa_new), self.q2(sa_new)).squeeze(-1)
        pi_loss = (alpha * logp - q_new).mean()
        self.pi_opt.zero_grad()
        pi_loss.backward()
        self.pi_opt.step()
        a_loss = -(self.log_alpha * (logp.detach() - self.act_dim)).mean()  # target entropy -act_dim
        self.a_opt.zero_grad()
        a_loss.backward()
        self.a_opt.step()
        with torch.no_grad():
            for net, tgt in ((self.q1, self.q1_t), (self.q2, self.q2_t)):
                for p, pt in zip(net.parameters(), tgt.parameters()):
                    pt.mul_(1 - self.tau).add_(self.tau * p)
        self.updates += 1
        return {"q_loss": float(q_loss.detach()), "pi_loss": float(pi_loss.detach()), "alpha": float(alpha)}

    def _train(self, designs: list[Design], env_steps: int) -> TrainResult:
        ctx = self.ctx
        batch = ctx.simulator.make_batch(ctx.space, designs, ctx.task, seed=ctx.next_seed())
        n = batch.num_envs
        feats = batch.features
        obs = batch.reset()
        sums = np.zeros(n)
        counts = np.zeros(n)
        episodes, metrics = [], {}
        collected = 0
        debt = 0.0
        while collected < env_steps:
            s = self._inputs(feats, obs)
            if self.total_steps < self.learning_starts:
                act = self.ctx.np_rng.uniform(-1, 1, size=(n, self.act_dim)).astype(np.float32)
            else:
                act = self._act(feats, obs, deterministic=False)
            res = batch.step(act)
            s2 = self._inputs(feats, res.final_obs)
            self.replay.add(s, act, res.reward, s2, res.terminated.astype(np.float32))
            for ep in res.episodes:
                sums[ep.index] += ep.ret
                counts[ep.index] += 1
                episodes.append(ep)
            obs = res.obs
            collected += n
            self.total_steps += n
            if self.total_steps >= self.learning_starts and self.replay.size >= self.batch_size:
                debt += self.updates_per_step * n
                while debt >= 1:
                    metrics = self._update()
                    debt -= 1
        batch.close()
        with np.errstate(invalid="ignore"):
            rets = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
        metrics = {**metrics, "sac_updates": float(self.updates)}
        return TrainResult(rets, collected, episodes, metrics)

    def _rollout(self, env: gym.Env, design: Design, obs: np.ndarray) -> Iterator[tuple[np.ndarray, float]]:
        """The deterministic policy on ``env`` from ``obs`` to the episode's end.

        Evaluation, :meth:`gait` and :meth:`render` all step episodes through this.

        Args:
            env: An environment of ``design`` (from ``ctx.simulator.make_env``), just reset.
            design: The design, for the policy's design features.
            obs: The observation of the reset.

        Yields:
            ``(command, reward)`` after each step; the command in the env's action bounds.
        """
        feats = self.ctx.space.features(design)[None]
        low, high = env.action_space.low, env.action_space.high
        done = False
        while not done:
            act = low + (self._act(feats, obs[None], deterministic=True)[0] + 1) * 0.5 * (high - low)
            obs, r, term, trunc, _ = env.step(act)
            done = term or trunc
            yield act, r

    def _evaluate(self, design: Design, episodes: int, seed: int) -> float:
        ctx = self.ctx
        env = ctx.simulator.make_env(ctx.space, design, ctx.task, seed)
        total = []
        try:
            for i in range(max(1, episodes)):  # episode i resets with seed + i, as design i of a batch does
                obs, _ = env.reset(seed=seed + i)
                total.append(sum(r for _, r in self._rollout(env, design, obs)))
        finally:
            env.close()
        return float(np.mean(total))

    def gait(self, design: Design) -> np.ndarray:
        """The deterministic pressure commands (kPa) over one episode, ``(20, 3)``."""
        ctx = self.ctx
        env = ctx.simulator.make_env(ctx.space, design, ctx.task)
        try:
            obs, _ = env.reset()
            return np.asarray([act for act, _ in self._rollout(env, design, obs)])
        finally:
            env.close()

    def render(self, design: Design, path: str, seconds: float = 20.0) -> str | None:
        """Frames (one per control period) of the deterministic policy on ``design`` plus its pressure commands."""
        from coopt_soft_fem.env import CrawlerEnv
        from coopt_soft_fem.render import write_frames

        ctx = self.ctx
        env = ctx.simulator.make_env(ctx.space, design, ctx.task)
        if not isinstance(env, CrawlerEnv):  # only the soft FEM's envs carry a mesh to draw
            env.close()
            return None
        try:
            obs, _ = env.reset()
            model = env.model
            parts = [(int(model.offsets[i]), int(model.offsets[i + 1])) for i in range(len(model.offsets) - 1)]
            frames, times, cmds, ret = [model.positions().copy()], [0.0], [], 0.0
            for act, r in self._rollout(env, design, obs) if seconds > 0 else ():
                ret += r
                cmds.append(act)
                frames.append(model.positions().copy())
                times.append(model.time)
                if len(cmds) * env.sub_steps * env.dt >= seconds:
                    break
        finally:
            env.close()
        write_frames(frames, times, parts, path, np.asarray(cmds), f"{list(design)}: {ret:.2f} cm")
        return path

    # -- state ---------------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        return {"policy": self.controller.state_dict(), "q1": self.q1.state_dict(), "q2": self.q2.state_dict(),
                "q1_t": self.q1_t.state_dict(), "q2_t": self.q2_t.state_dict(),
                "log_alpha": self.log_alpha.detach().clone(), "pi_opt": self.pi_opt.state_dict(),
                "q_opt": self.q_opt.state_dict(), "a_opt": self.a_opt.state_dict(), "replay": self.replay.state(),
                "total_steps": self.total_steps, "updates": self.updates, "generator": self.gen.get_state()}

    def controller_state(self) -> dict[str, Any]:
        return {"policy": self.controller.state_dict()}  # not the replay buffer

    def load_controller_state(self, state: dict[str, Any]) -> None:
        self.controller.load_state_dict(state["policy"])

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.controller.load_state_dict(state["policy"])
        for k in ("q1", "q2", "q1_t", "q2_t"):
            getattr(self, k).load_state_dict(state[k])
        with torch.no_grad():
            self.log_alpha.copy_(state["log_alpha"])
        self.pi_opt.load_state_dict(state["pi_opt"])
        self.q_opt.load_state_dict(state["q_opt"])
        self.a_opt.load_state_dict(state["a_opt"])
        self.replay.load(state["replay"])
        self.total_steps, self.updates = int(state["total_steps"]), int(state["updates"])
        if "generator" in state:  # absent from checkpoints of versions that sampled from the global generator
            self.gen.set_state(state["generator"])
