"""The one forward kinematics (rrtcore.arm.mdh.fk_mdh_batch) against the plain product of the MDH transforms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rrtcore.arm.collision import _chain
from rrtcore.arm.constants import ARM_LOWER_LIMITS, ARM_UPPER_LIMITS, MDH_TABLE, MDHRow
from rrtcore.arm.mdh import fk_mdh_batch, mdh_transform
from rrtcore.arm.task_space import tool_poses


def product(q: np.ndarray, table: tuple[MDHRow, ...] = MDH_TABLE, tool: np.ndarray | None = None) -> np.ndarray:
    """(n + 1, 4, 4) frames {0} -> {1..n} and -> tool, multiplied out link by link."""
    acc, out = np.eye(4), []
    for qi, row in zip(q, table, strict=True):
        acc = acc @ mdh_transform(row.alpha, row.a, qi + row.theta_offset, row.d)
        out.append(acc)
    out.append(acc if tool is None else acc @ tool)
    return np.stack(out)


@pytest.fixture
def qs() -> np.ndarray:
    return np.random.default_rng(5).uniform(ARM_LOWER_LIMITS, ARM_UPPER_LIMITS, (50, 6))


def test_batch_and_single_match_the_product(qs: np.ndarray) -> None:
    batch = fk_mdh_batch(qs)
    assert batch.shape == (50, 7, 4, 4)
    for q, frames in zip(qs, batch, strict=True):
        np.testing.assert_allclose(frames, product(q), atol=1e-14)
        np.testing.assert_allclose(fk_mdh_batch(q), frames, atol=1e-15)
    np.testing.assert_allclose(fk_mdh_batch(qs.reshape(5, 10, 6)).reshape(50, 7, 4, 4), batch, atol=0)


def test_another_table_and_a_tool(qs: np.ndarray) -> None:
    table = (MDHRow(0.0, 0.0, 0.0, 0.3), MDHRow(math.pi / 2, 0.1, 0.2, 0.0), MDHRow(-0.4, 0.25, 0.0, 0.05))
    tool = mdh_transform(0.3, 0.02, -0.5, 0.1)
    for q in qs[:10, :3]:
        np.testing.assert_allclose(fk_mdh_batch(q, table, tool), product(q, table, tool), atol=1e-14)


def test_the_collision_model_and_the_task_space_use_it(qs: np.ndarray) -> None:
    frames = fk_mdh_batch(qs)
    side_by_side = np.concatenate(list(np.moveaxis(frames[:, :6], 1, 0)), axis=-1)  # (50, 4, 24)
    np.testing.assert_array_equal(_chain(qs), side_by_side)
    np.testing.assert_array_equal(_chain(qs[0]), side_by_side[0])
    np.testing.assert_array_equal(tool_poses(qs), frames[:, -1])
