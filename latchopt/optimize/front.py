"""The non-dominated front of a table of evaluations, and its hypervolume (pymoo)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from .objectives import OBJECTIVES

__all__ = ["pareto_front", "hypervolume"]


def pareto_front(df: pd.DataFrame, columns: list[str]) -> pd.DataFrame:
    """Non-dominated feasible designs (minimisation), one row per distinct design."""
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    feas = df[df["feasible"]].copy()
    if feas.empty:
        return feas
    # S is in every record: two rows alike in it and in the objectives are one design
    feas = feas.drop_duplicates(subset=columns + [OBJECTIVES["friction_sensitivity"].column])
    F = feas[columns].to_numpy(float)
    idx = NonDominatedSorting().do(F, only_non_dominated_front=True)
    return feas.iloc[np.sort(idx)].sort_values(columns[-1]).reset_index(drop=True)


def hypervolume(front: pd.DataFrame, columns: list[str], ref: tuple[float, ...]) -> float:
    """Hypervolume of ``front`` in ``columns`` up to the reference point (0 without one)."""
    if front.empty or not ref:
        return 0.0
    from pymoo.indicators.hv import HV

    F = front[columns].to_numpy(float)
    F = F[np.all(F < np.array(ref), axis=1)]
    return float(HV(ref_point=np.array(ref))(F)) if len(F) else 0.0
