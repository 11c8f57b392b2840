from __future__ import annotations

import pytest

from harvest_plan.executive.audit import contact_kind


@pytest.mark.parametrize(
    ("pair", "kind"),
    [
        (("upper_ee", "fruit_3"), "arm-fruit"),
        (("target_1", "lower_forearm_link"), "arm-fruit"),
        (("branch_2", "upper_wrist_1_link"), "arm-trellis"),
        (("lower_ee", "post_0"), "arm-trellis"),
        (("wire_1", "lower_ee"), "arm-trellis"),
        (("upper_forearm_link", "lower_ee"), "arm-arm"),
        (("body", "upper_upper_arm_link"), "arm-body"),
        (("upper_wrist_3_link", "upper_base_link"), "self"),
    ],
)
def test_contact_kind(pair: tuple[str, str], kind: str) -> None:
    assert contact_kind(pair) == kind
