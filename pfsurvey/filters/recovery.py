"""Depletion recovery: re-seed a generation around the last estimate.

When no sample of step ``t`` survives within the draw budget (a floorplan error or a bad
PDR step), `recover` re-seeds generation ``t`` around the previous generation's weighted
mean: position = estimate + a uniform point in a disc of ``radius_m`` + one step with
length noise ``noise_factor * sigma_l`` and heading noise ``heading_sigma_rad``, kept where
it lies in the walkable area (hook weights still apply). If even that finds nothing (an
estimate far outside the floor), the re-seeded samples are kept unconstrained. Re-seeded
particles keep a parent, drawn from the previous generation by multinomial resampling
(`pfsurvey.filters.resampling.multinomial`), so the ancestor tree stays connected.
"""

from __future__ import annotations

import numpy as np

from pfsurvey.filters.buffers import CandidateBatch, Generation, put_candidates
from pfsurvey.filters.resampling import multinomial
from pfsurvey.filters.sampling import draw_until
from pfsurvey.filters.specs import KLDParams, RecoverySpec, StepHook, StepModel

__all__ = ["recover", "depletion_warning"]


def recover(
    prev: Generation,
    dth: float,
    model: StepModel,
    rs: RecoverySpec,
    floorplan,
    kld: KLDParams,
    table: np.ndarray,
    n_target: int,
    max_draws: int,
    rng: np.random.Generator,
    hook: StepHook | None,
    t: int,
    batch: CandidateBatch,
    centre: tuple[float, float, float] | None = None,
) -> tuple[np.ndarray, int]:
    """Re-seed generation ``t`` into ``batch`` (see the module docstring).

    Parameters
    ----------
    prev : Generation
        Generation ``t - 1``.
    dth : float, rad
        Step ``t``'s heading change.
    model, rs, kld
        The run's specs.
    floorplan
        ``contains`` (see `pfsurvey.filters.pf`).
    table : (K,) int64
        The KLD table (`pfsurvey.filters.kld.n_req_table`).
    n_target : int
        Particles aimed at (sizes the first batch).
    max_draws : int
        Draw budget of each of the two attempts.
    rng : numpy.random.Generator
    hook : StepHook or None
        Its ``weight`` applies to the constrained attempt.
    t : int
    batch : CandidateBatch
        The candidate batch (`pfsurvey.filters.buffers.BATCH_KEYS`).
    centre : (x, y, radius) in m, optional
        Re-seed around this point in a disc of this radius instead of around the previous
        generation's mean (a check-in far from every particle,
        `pfsurvey.filters.checkin_hook.CheckinHook.reseed`).

    Returns
    -------
    chosen : (n,) int64
        Kept candidates of ``batch``.
    drawn : int
        Samples drawn by both attempts.
    """
    if centre is None:
        cx = float(np.dot(prev.w, prev.x))
        cy = float(np.dot(prev.w, prev.y))
        radius = rs.radius_m
    else:
        cx, cy, radius = (float(v) for v in centre)

    def sample(m: int, constrained: bool = True) -> dict[str, np.ndarray]:
        anc = multinomial(prev.w, m, rng)
        r = radius * np.sqrt(rng.random(m))
        phi = rng.random(m) * 2.0 * np.pi
        th = prev.th[anc] + dth + rs.heading_sigma_rad * rng.standard_normal(m)
        own = model.draw_lengths(rng, m)
        ln = own + rs.noise_factor * model.sigma_l_m * rng.standard_normal(m)
        x = cx + r * np.cos(phi) + ln * np.cos(th)
        y = cy + r * np.sin(phi) + ln * np.sin(th)
        w = np.ones(m)
        if constrained:
            alive = floorplan.contains(x, y)
            if hook is not None:
                w = np.asarray(hook.weight(t, anc, prev.x[anc], prev.y[anc], x, y, th), np.float64)
                alive &= w > 0
        else:
            alive = np.ones(m, np.bool_)
        return {"x": x, "y": y, "th": th, "alive": alive, "parent": anc, "w": w, "ln": own}

    chosen, drawn = draw_until(
        lambda m, o: put_candidates(batch, o, sample(m), kld),
        batch,
        kld,
        table,
        max_draws,
        4 * n_target,
    )
    if chosen.size == 0:
        chosen, d2 = draw_until(
            lambda m, o: put_candidates(batch, o, sample(m, False), kld),
            batch,
            kld,
            table,
            max_draws,
            n_target,
        )
        drawn += d2
    return chosen, drawn


def depletion_warning(recovered: np.ndarray, check: str) -> str | None:
    """The warning a stage gives for a run's recoveries, None without any.

    Parameters
    ----------
    recovered : (T,) bool
        `pfsurvey.filters.history.ParticleHistory.recovered`.
    check : str
        What the user should check, e.g. ``"the floorplan and the start position"``.
    """
    n_rec = int(np.count_nonzero(recovered))
    if not n_rec:
        return None
    first = np.flatnonzero(recovered)[:5].tolist()
    return (
        f"particle depletion: re-seeded {n_rec} time(s) (steps {first}"
        f"{'...' if n_rec > 5 else ''}); check {check}"
    )
