"""The next-frame model, its auto-conditioned training (acRNN) and its rollouts, in torch.

torch is imported inside the functions: the rest of the study (data, metrics, report) runs
without it.

- **model** (:func:`make_net`): a GRU and a linear head predicting the change of the next
  normalised row, ``x_{t+1} = x_t + head(gru(x_<=t))``.
- **auto-conditioned training** (:func:`train`, Zhou et al., "Auto-Conditioned Recurrent
  Networks for Extended Complex Human Motion Synthesis", ICLR 2018): on each window the input
  alternates between blocks of ``gt_len`` ground-truth rows and ``self_len`` rows the model
  fed itself (its previous prediction, gradients flowing through), so that it learns to
  recover from its own errors; the loss is the MSE of every prediction against the truth.
- **validation** every ``eval_every`` steps: the next-frame error, teacher-forced, of the
  held-out ranges, in metres of root-relative joint positions (the ``joint_pos`` columns,
  unnormalised), the same quantity for every feature set.
- **rollouts** (:func:`rollout`): warm up on ``warmup`` true rows, then feed the model its
  own predictions for ``k`` rows, several starts in one batch.
"""

from __future__ import annotations

import dataclasses
from typing import Any, List, Sequence, Tuple

import numpy as np

Array = np.ndarray


@dataclasses.dataclass
class Config:
    """Training recipe (the same for every feature set)."""

    steps: int = 500
    hidden: int = 128
    layers: int = 1
    window: int = 40
    batch: int = 16
    lr: float = 2e-3
    gt_len: int = 5
    self_len: int = 5
    eval_every: int = 50
    warmup: int = 10


def make_net(dim: int, cfg: Config, seed: int) -> Any:
    """A GRU + linear head on rows of ``dim`` columns, initialised from ``seed``."""
    import torch  # optional dependency: the study's models need it

    torch.manual_seed(seed)

    class Net(torch.nn.Module):  # type: ignore[misc]
        def __init__(self) -> None:
            super().__init__()
            self.gru = torch.nn.GRU(dim, cfg.hidden, num_layers=cfg.layers, batch_first=True)
            self.head = torch.nn.Linear(cfg.hidden, dim)

        def forward(self, x: Any, h: Any = None) -> Tuple[Any, Any]:
            out, h = self.gru(x, h)
            return x + self.head(out), h

    return Net()


def block_pattern(window: int, gt_len: int, self_len: int) -> List[Tuple[bool, int]]:
    """The (ground truth?, length) blocks covering ``window`` inputs, starting with truth.

    Examples
    --------
    >>> block_pattern(12, 5, 5)
    [(True, 5), (False, 5), (True, 2)]
    >>> block_pattern(4, 5, 0)
    [(True, 4)]
    """
    out: List[Tuple[bool, int]] = []
    t, gt = 0, True
    while t < window:
        n = gt_len if gt else self_len
        if n > 0:
            n = min(n, window - t)
            out.append((gt, n))
            t += n
        gt = not gt
    return out


def windows(ranges: Sequence[Tuple[int, int]], width: int, n: int, gen: Any) -> List[int]:
    """``n`` window starts (indices into the concatenated rows) of ``width + 1`` rows inside
    one range each, ranges drawn in proportion to their number of windows."""
    counts = np.array([max(0, b - a - width) for a, b in ranges], dtype=float)
    if counts.sum() <= 0:
        raise ValueError(f"no training range holds {width + 1} rows")
    pick = gen.choice(len(ranges), size=n, p=counts / counts.sum())
    return [int(ranges[i][0] + gen.integers(0, int(counts[i]))) for i in pick]


def train(
    net: Any,
    z: Array,
    train_ranges: Sequence[Tuple[int, int]],
    val_ranges: Sequence[Tuple[int, int]],
    val_error: Any,
    cfg: Config,
    seed: int,
) -> List[Tuple[int, float]]:
    """Auto-conditioned training on the rows ``z[a:b]`` of each training range.

    Parameters
    ----------
    net : the model of :func:`make_net`
    z : ndarray, shape (N, D)
        Normalised rows of all clips, concatenated; ranges index into it.
    train_ranges, val_ranges : sequences of (start, stop)
    val_error : callable
        ``val_error(pred_rows_per_range)`` -> metres, given the teacher-forced predictions
        (normalised, ``pred[i]`` predicts row ``i + 1`` of its range).
    cfg : Config
    seed : int
        Window sampling seed.

    Returns
    -------
    list of (step, validation error in metres), step 0 included.
    """
    import torch  # optional dependency: the study's models need it

    gen = np.random.default_rng(seed)
    width = min(cfg.window, max(b - a for a, b in train_ranges) - 1)
    pattern = block_pattern(width, cfg.gt_len, cfg.self_len)
    zt = torch.tensor(z, dtype=torch.float32)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    curve = [(0, validate(net, zt, val_ranges, val_error))]
    for it in range(1, cfg.steps + 1):
        starts = windows(train_ranges, width, cfg.batch, gen)
        idx = torch.as_tensor(np.array(starts)[:, None] + np.arange(width + 1)[None])
        win = zt[idx]  # (B, width + 1, D)
        preds = []
        h = None
        t = 0
        x_last = None
        for gt, n in pattern:
            if gt:
                out, h = net(win[:, t : t + n], h)
                preds.append(out)
                x_last = out[:, -1:]
            else:
                for _ in range(n):
                    x_last, h = net(x_last, h)
                    preds.append(x_last)
            t += n
        pred = torch.cat(preds, dim=1)
        loss = torch.mean((pred - win[:, 1:]) ** 2)
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(net.parameters(), 1.0)
        opt.step()
        if it % cfg.eval_every == 0 or it == cfg.steps:
            curve.append((it, validate(net, zt, val_ranges, val_error)))
    return curve


def teacher_forced(net: Any, zt: Any, ranges: Sequence[Tuple[int, int]]) -> List[Array]:
    """Next-row predictions of each range given its true rows: ``out[i]`` predicts row
    ``a + i + 1`` (shape (b - a - 1, D), normalised)."""
    import torch  # optional dependency: the study's models need it

    outs = []
    with torch.no_grad():
        for a, b in ranges:
            out, _ = net(zt[None, a : b - 1])
            outs.append(np.asarray(out[0].numpy(), dtype=np.float64))
    return outs


def validate(net: Any, zt: Any, ranges: Sequence[Tuple[int, int]], val_error: Any) -> float:
    return float(val_error(teacher_forced(net, zt, ranges)))


def rollout(net: Any, z: Array, starts: Sequence[int], k: int, warmup: int) -> Array:
    """Rows ``t0 .. t0 + k - 1`` predicted from rows ``t0 - warmup .. t0 - 1`` for each start.

    Returns
    -------
    ndarray, shape (len(starts), k, D), normalised.
    """
    import torch  # optional dependency: the study's models need it

    zt = torch.tensor(z, dtype=torch.float32)
    idx = torch.as_tensor(np.asarray(starts)[:, None] + np.arange(-warmup, 0)[None])
    with torch.no_grad():
        out, h = net(zt[idx])
        x = out[:, -1:]
        preds = [x]
        for _ in range(k - 1):
            x, h = net(x, h)
            preds.append(x)
        return np.asarray(torch.cat(preds, dim=1).numpy(), dtype=np.float64)
