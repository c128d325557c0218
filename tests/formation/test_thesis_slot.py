"""The formation sweep's `thesis-2.2R` configuration: the thesis' k, l and γ
with only the slot widened; a run whose FM estimate leaves room forms."""

from rmr.formation.experiments import FORMATION_CONFIGS, formation_job


def test_only_the_slot_differs_from_the_thesis():
    thesis, wide = FORMATION_CONFIGS["thesis"], FORMATION_CONFIGS["thesis-2.2R"]
    assert thesis == {"thesis": True} and wide == {**thesis, "slot_radii": 2.2}


def test_with_room_on_the_circle_the_wider_slot_forms():
    rows = [formation_job(("thesis-2.2R", 6, seed))[0] for seed in range(3)]
    roomy = [r for r in rows if r["fm_estimate"] >= 6]
    assert roomy
    assert all(r["success"] for r in roomy), [r["reason"] for r in roomy]
