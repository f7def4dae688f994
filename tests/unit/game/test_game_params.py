import pytest

from game.blocks import BLACK_REGIONS, N_BLOCK_TYPES, black_polygon, rotate_cw
from game.errors import GameParamsError
from game.layout import Layout
from game.params import GameParams


def test_defaults_follow_the_paper() -> None:
    params = GameParams()
    assert (params.n_cells, params.pre_completed, params.to_place) == (24, 5, 19)
    assert params.gripper_ns == 1_300_000_000


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"rows": 0}, "rows"),
        ({"rows": 3, "cols": 3}, r"rows \* cols"),
        ({"pre_completed": 24}, "pre_completed"),
        ({"pre_completed": -1}, "pre_completed"),
        ({"gripper_s": 0.0}, "gripper_s"),
        ({"pick_radius_mm": -5.0}, "pick_radius_mm"),
        ({"cell_gap_mm": -1.0}, "cell_gap_mm"),
        ({"cell_mm": 200.0}, "stock_spacing_mm"),
        ({"cols": 12}, "pattern"),
    ],
)
def test_bad_values_name_the_field(changes: dict[str, float], field: str) -> None:
    with pytest.raises(GameParamsError, match=field) as info:
        GameParams(**changes)  # type: ignore[arg-type]
    assert isinstance(info.value, ValueError)


def test_every_orientation_of_every_type_looks_different() -> None:
    shapes = {
        (t, o): frozenset((round(x, 6), round(y, 6)) for x, y in black_polygon(t, o))
        for t in range(N_BLOCK_TYPES)
        for o in range(4)
    }
    assert len(set(shapes.values())) == 16
    assert black_polygon(2, 1) == ((1.0, 0.0), (1.0, 0.5), (0.5, 0.5), (0.5, 0.0))  # top-right quadrant
    assert black_polygon(1, 4) == BLACK_REGIONS[1]
    assert [rotate_cw(o) for o in range(4)] == [1, 2, 3, 0]


def test_layout_separates_stock_and_workspace() -> None:
    params = GameParams()
    layout = Layout.from_params(params)
    assert len(layout.cell_centres_mm) == 24 and len(layout.stock_centres_mm) == 4
    assert all(layout.stock_area.contains(x, y) for x, y in layout.stock_centres_mm)
    half_mm = params.cell_mm / 2
    for x, y in layout.cell_centres_mm:
        assert layout.workspace.contains(x - half_mm, y - half_mm)
        assert layout.workspace.contains(x + half_mm, y + half_mm)
    stock = layout.stock_centres_mm
    gaps_mm = [
        ((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2) ** 0.5 for i, a in enumerate(stock) for b in stock[i + 1 :]
    ]
    assert min(gaps_mm) >= 150.0
    # Row-major: cell 1 is right of cell 0, cell 6 below it.
    assert layout.cell_centres_mm[1][0] > layout.cell_centres_mm[0][0]
    assert layout.cell_centres_mm[6][1] > layout.cell_centres_mm[0][1]
    assert layout.cell_centres_mm[6][0] == pytest.approx(layout.cell_centres_mm[0][0])
