"""Learning the sweeping skill: recordings -> attractor data -> TP-GMM (thesis §4.3.2).

Each recording becomes attractor data (4.7, 4.9; the thesis's gains) with quaternion sign
continuity, and the frames of (4.3.2): P = 2 (the other hand, the area) or P = 1 (the area
alone, the comparison model of §4.3.3). One 15-D TP-GMM encodes both arms.
"""

from __future__ import annotations

from dataclasses import dataclass

from ...learning.demonstration import Dataset
from ...learning.tpgmm import TPGMM
from ...skills.bimanual.recording import BimanualRecording

N_COMPONENTS = 10  # the thesis's K
# m^2 on positions (5.5 mm), the same on quaternion and time coordinates. EM's regulariser
# is a prior that weighs more on rarely used components (tpgmm_wbc.learning.em): at 5e-5 and above,
# the P = 1 model's EM, run to convergence, merges all components into one (its GMR no
# longer sweeps). Much lower values make frame 1 so precise that, with P = 2, the pair of
# hands follows itself away under a push (1e-5: no recovery within 4 s).
REGULARISATION = 3e-5
# EM's iteration cap, above what every K fitted here needs to converge (the K = 10 models
# 38 (P = 2) and 60 (P = 1) iterations; the BIC candidate K = 6 162, beyond the default 100,
# where it stopped unconverged with a BIC 36 500 higher than its converged one).
EM_MAX_ITER = 500


@dataclass
class LearnedSkill:
    """A fitted model with its learning data and the EM/BIC figures."""

    model: TPGMM
    dataset: Dataset
    n_frames: int
    bic: dict[int, float]


def dataset(recordings: list[BimanualRecording], with_other_hand: bool = True) -> Dataset:
    """Learning data of all recordings (frames: other hand + area, or the area alone).

    Quaternion signs: each hand's first sample is taken on the hemisphere of the identity
    (``w >= 0``) and each sequence is made continuous (ch. 4.3.1); the demonstrations' hand
    orientations differ by a few degrees, so this puts them all on one hemisphere.
    """
    demos = [r.demonstration(with_other_hand=with_other_hand) for r in recordings]
    frames = "other hand, area" if with_other_hand else "area"
    return Dataset(demos, metadata={"skill": "bimanual sweeping", "frames": frames, "layout": "[t, xL, eL, xR, eR]"})


def learn(
    recordings: list[BimanualRecording],
    n_components: int | None = N_COMPONENTS,
    with_other_hand: bool = True,
    candidates: tuple[int, ...] = (),
    seed: int = 0,
    reg: float = REGULARISATION,
) -> LearnedSkill:
    """Fit the TP-GMM with ``n_components`` Gaussians (None: the K of lowest BIC among
    ``candidates``); the BIC of every K fitted (``n_components`` and ``candidates``, each
    fitted once) is reported in ``LearnedSkill.bic``. ``reg``: EM's regulariser, m^2 (see
    :data:`REGULARISATION`); ``seed``: EM's initialisation."""
    if n_components is None and not candidates:
        from ...errors import InputError

        raise InputError("candidates", "at least one K when n_components is None", "none")
    data = dataset(recordings, with_other_hand)
    local = data.local_data()
    ks = sorted(set(candidates) | ({n_components} if n_components is not None else set()))
    models = {k: TPGMM.fit(local, k, reg=reg, seed=seed, max_iter=EM_MAX_ITER) for k in ks}
    bic = {k: float(model.bic(local)) for k, model in models.items()}
    chosen = min(bic, key=bic.get) if n_components is None else n_components
    return LearnedSkill(models[chosen], data, 2 if with_other_hand else 1, bic)
