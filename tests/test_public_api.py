"""Every name in the public __all__ imports (catches drift between __all__ and modules)."""

from __future__ import annotations

import harvest_plan


def test_every_public_name_imports() -> None:
    assert harvest_plan.__all__ == sorted(harvest_plan.__all__)
    assert set(harvest_plan.__all__) == {*harvest_plan._EXPORTS, "__version__"}
    for name in harvest_plan.__all__:
        assert getattr(harvest_plan, name) is not None, name


def test_unknown_name_raises_attribute_error() -> None:
    try:
        harvest_plan.no_such_name  # noqa: B018
    except AttributeError as e:
        assert "no_such_name" in str(e)
    else:
        raise AssertionError("expected AttributeError")
