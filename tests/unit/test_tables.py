"""The one table-to-dataclass reader: types, ranges, unknown keys, non-finite numbers, nested
tables, the error format, and reading TOML files."""

from __future__ import annotations

import enum
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import pytest

from cgsim.errors import ConfigError
from cgsim.tables import Checked, check_fields, from_table, read_toml, setting, to_table

WHERE = "f.toml"


class Mode(enum.StrEnum):
    FAST = "fast"
    SAFE = "safe"


@dataclass(frozen=True)
class Inner(Checked):
    where = "test config"
    prefix = "inner"

    beta: float = setting(0.04, gt=0)
    count: int = setting(3, ge=1, le=10)
    frac: float = setting(0.5, ge=0, lt=1)
    limit: float = setting(1.0, gt=0, allow_inf=True)


@dataclass(frozen=True)
class Outer:
    name: str = "x"
    flag: bool = False
    mode: Mode = Mode.FAST
    colour: Literal["red", "blue"] = "red"
    rate: float = setting(10.0, gt=0)
    size: float | None = setting(None, gt=0)
    pair: tuple[float, float] = (0.0, 1.0)
    tags: tuple[str, ...] = ()
    points: list[int] = field(default_factory=list)
    options: dict[str, Any] = field(default_factory=dict)
    kind: str = setting("a", choices=("a", "b"))
    inner: Inner = field(default_factory=Inner)
    source: str = field(default="", compare=False)


@dataclass
class Needs:
    required: int
    other: int = 0

    def __post_init__(self) -> None:
        if self.other > self.required:
            raise ConfigError(f"field 'other' = {self.other}: must be <= required")


def read(table: Any, cls: type = Outer, **fixed: Any) -> Any:
    return from_table(cls, table, where=WHERE, **fixed)


def test_empty_table_gives_the_defaults_and_values_are_converted():
    assert read({}) == Outer()
    cfg = read(
        {
            "rate": 5,  # an int is a valid float and becomes one
            "mode": "safe",
            "pair": [2, 3.5],
            "tags": ["a", "b"],
            "points": [1, 2],
            "options": {"k": 1},
            "size": 2.0,
            "inner": {"beta": 1, "limit": math.inf},
        }
    )
    assert cfg.rate == 5.0 and type(cfg.rate) is float
    assert cfg.mode is Mode.SAFE
    assert cfg.pair == (2.0, 3.5) and cfg.tags == ("a", "b") and cfg.points == [1, 2]
    assert cfg.inner == Inner(beta=1.0, limit=math.inf)
    assert read({"size": None}).size is None


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"rate": "fast"}, "field 'rate' = 'fast': must be a number"),
        ({"rate": True}, "field 'rate' = True: must be a number"),  # a bool is not a number
        ({"flag": 1}, "field 'flag' = 1: must be true or false"),
        ({"name": 3}, "field 'name' = 3: must be a string"),
        ({"inner": {"count": 2.0}}, "field 'inner.count' = 2.0: must be an integer"),
        ({"mode": "slow"}, "field 'mode' = 'slow': must be one of ['fast', 'safe']"),
        ({"colour": "green"}, "field 'colour' = 'green': must be one of ['red', 'blue']"),
        ({"pair": [1.0]}, "field 'pair' = [1.0]: must be an array of 2 values"),
        ({"pair": [1.0, "b"]}, "field 'pair[1]' = 'b': must be a number"),
        ({"tags": "a"}, "field 'tags' = 'a': must be an array"),
        ({"points": [1, "2"]}, "field 'points[1]' = '2': must be an integer"),
        ({"options": 7}, "field 'options' = 7: must be a table"),
        ({"size": "big"}, "field 'size' = 'big': must be a number"),
    ],
)
def test_wrong_types(table, message):
    with pytest.raises(ConfigError, match=re.escape(f"{WHERE}: {message}")):
        read(table)


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"rate": 0.0}, "field 'rate' = 0.0: must be > 0"),
        ({"size": -1.0}, "field 'size' = -1.0: must be > 0"),
        ({"kind": "c"}, "field 'kind' = 'c': must be one of ['a', 'b']"),
        ({"inner": {"beta": -0.5}}, "field 'inner.beta' = -0.5: must be > 0"),
        ({"inner": {"count": 0}}, "field 'inner.count' = 0: must be >= 1"),
        ({"inner": {"count": 11}}, "field 'inner.count' = 11: must be <= 10"),
        ({"inner": {"frac": 1.0}}, "field 'inner.frac' = 1.0: must be < 1"),
    ],
)
def test_out_of_range(table, message):
    with pytest.raises(ConfigError, match=re.escape(f"{WHERE}: {message}")):
        read(table)


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"rate": math.nan}, "field 'rate' = nan: must be a finite number"),
        ({"rate": math.inf}, "field 'rate' = inf: must be a finite number"),
        ({"inner": {"beta": -math.inf}}, "field 'inner.beta' = -inf: must be a finite number"),
        ({"inner": {"limit": math.nan}}, "field 'inner.limit' = nan: must be a finite number"),
    ],
)
def test_non_finite_numbers_are_refused_unless_allowed(table, message):
    with pytest.raises(ConfigError, match=re.escape(f"{WHERE}: {message}")):
        read(table)
    assert read({"inner": {"limit": math.inf}}).inner.limit == math.inf  # allow_inf


def test_unknown_keys_name_the_table_and_list_the_known_ones():
    with pytest.raises(ConfigError) as err:
        read({"rate": 1.0, "colur": "red"})
    assert str(err.value).startswith(f"{WHERE}: unknown field(s) ['colur']; known: [")
    assert "'colour'" in str(err.value) and "'source'" in str(err.value)
    with pytest.raises(ConfigError, match=re.escape("unknown field(s) in [inner] ['gamma']")):
        read({"inner": {"gamma": 1}})
    with pytest.raises(ConfigError, match=re.escape("unknown field(s) ['source']")):
        read({"source": "a.toml"}, source="b.toml")  # a fixed value is not the file's to set


def test_nested_table_and_top_level_must_be_tables():
    with pytest.raises(ConfigError, match=re.escape(f"{WHERE}: field 'inner' = 3: must be a tab")):
        read({"inner": 3})
    with pytest.raises(ConfigError, match=re.escape(f"{WHERE}: field '(top level)' = [1]")):
        read([1])
    with pytest.raises(ConfigError, match=re.escape("field 'sub' = 'x': must be a table")):
        from_table(Outer, "x", where=WHERE, prefix="sub")


def test_fixed_values_missing_fields_and_post_init_errors():
    assert read({}, source="mine.toml").source == "mine.toml"
    with pytest.raises(ConfigError, match=re.escape(f"{WHERE}: missing field(s) ['required']")):
        read({}, Needs)
    # a cross-field error from __post_init__ gets the file in front (once)
    with pytest.raises(ConfigError, match=re.escape(f"{WHERE}: field 'other' = 5: must be <=")):
        read({"required": 1, "other": 5}, Needs)
    assert read({"required": 2}, Needs) == Needs(2)


def test_check_fields_holds_code_built_configs_to_the_same_rules():
    with pytest.raises(ConfigError, match=re.escape("test config: field 'inner.beta' = 0.0")):
        Inner(beta=0.0)  # Checked: __post_init__ calls check_fields
    inner = Inner()
    object.__setattr__(inner, "count", 0)  # past Inner's own check
    with pytest.raises(ConfigError, match=re.escape("code: field 'inner.count' = 0: must be >= 1")):
        check_fields(Outer(inner=inner), "code")  # nested configs are checked too
    with pytest.raises(ConfigError, match=re.escape("code: field 'rate' = nan")):
        check_fields(Outer(rate=math.nan), "code")
    check_fields(Outer(), "code")


def test_to_table_inverts_from_table():
    cfg = read({"mode": "safe", "pair": [1, 2], "tags": ["t"], "inner": {"count": 5}})
    table = to_table(cfg)
    assert table["mode"] == "safe" and table["pair"] == [1.0, 2.0] and table["inner"]["count"] == 5
    table.pop("source")
    assert read(table) == cfg


def test_read_toml(tmp_path: Path):
    good = tmp_path / "good.toml"
    good.write_text('name = "a"\n[inner]\nbeta = 0.5\n')
    assert read_toml(good) == {"name": "a", "inner": {"beta": 0.5}}
    with pytest.raises(ConfigError, match=re.escape(f"{tmp_path}: is a folder, not a planner")):
        read_toml(tmp_path, "planner")
    with pytest.raises(ConfigError, match=re.escape(f"{tmp_path / 'none.toml'}: no such world")):
        read_toml(tmp_path / "none.toml", "world")
    binary = tmp_path / "b.toml"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe\x00")
    with pytest.raises(ConfigError, match=r"b\.toml: not a config TOML file \(not UTF-8 text\)"):
        read_toml(binary)
    bad = tmp_path / "bad.toml"
    bad.write_text("rate = = 1\n")
    with pytest.raises(ConfigError, match=r"bad\.toml: not valid TOML"):
        read_toml(bad)
