"""`records.record` behaves as `dataclasses.dataclass` does for what the package uses: each
property is checked against a dataclass declared alike."""

import copy
import dataclasses
import pickle

import pytest

from polymorph_cli import records
from polymorph_cli.records import field, record


def _declare(decorate, fld, **options):
    @decorate(**options)
    class Point:
        x: float
        y: float = 0.0
        tags: list = fld(default_factory=list)
        note: str = fld(default="", compare=False)

    return Point


BOTH = [(dataclasses.dataclass, dataclasses.field), (record, field)]


@pytest.mark.parametrize("frozen", [True, False])
def test_init_defaults_repr_and_equality_match_dataclasses(frozen):
    made = [_declare(d, f, frozen=frozen) for d, f in BOTH]
    for Point in made:
        p = Point(1.0, note="a")
        assert (p.x, p.y, p.tags, p.note) == (1.0, 0.0, [], "a")
        assert Point(1.0).tags is not Point(1.0).tags  # a fresh default each time
        assert Point(1.0, 2.0) == Point(x=1.0, y=2.0, note="other")  # note does not compare
        assert Point(1.0) != Point(2.0)
        assert Point(1.0).__eq__(object()) is NotImplemented
        assert Point.y == 0.0 and "tags" not in Point.__dict__  # class attributes as dataclasses leave them
    reprs = [repr(Point(1.0, 2.0, [3], "n")) for Point in made]
    assert reprs[0].split("(", 1)[1] == reprs[1].split("(", 1)[1]
    hashable = [Point.__hash__ is not None for Point in made]
    assert hashable == [frozen, frozen]


def test_frozen_records_refuse_assignment_as_dataclasses_do():
    for decorate, fld in BOTH:
        p = _declare(decorate, fld, frozen=True)(1.0)
        with pytest.raises(AttributeError):
            p.x = 2.0
        with pytest.raises(AttributeError):
            del p.x
    with pytest.raises(records.FrozenInstanceError):
        _declare(record, field, frozen=True)(1.0).y = 3.0


@pytest.mark.parametrize("call", [
    lambda P: P(),  # a required field missing
    lambda P: P(1.0, 2.0, [], "n", "extra"),
    lambda P: P(1.0, x=2.0),
    lambda P: P(1.0, z=2.0),
])
def test_bad_calls_raise_type_error_as_dataclasses_do(call):
    for decorate, fld in BOTH:
        with pytest.raises(TypeError):
            call(_declare(decorate, fld))


@pytest.mark.parametrize("decorate", [dataclasses.dataclass, record])
def test_keyword_only_post_init_and_own_methods(decorate):
    seen = []

    @decorate(frozen=True, kw_only=True)
    class Params:
        a: int = 1
        b: int

        def __post_init__(self):
            seen.append((self.a, self.b))

        def __repr__(self):
            return "mine"

    assert Params(b=2).a == 1 and seen == [(1, 2)]
    assert repr(Params(b=2)) == "mine"
    with pytest.raises(TypeError):
        Params(1, 2)


def test_identity_equality_with_eq_false():
    for decorate, fld in BOTH:
        Point = _declare(decorate, fld, frozen=True, eq=False)
        p = Point(1.0)
        assert p == p and p != Point(1.0)
        assert hash(p) == object.__hash__(p)


def test_fields_asdict_astuple_replace():
    Point = _declare(record, field, frozen=True)
    p = Point(1.0, 2.0, [[1]], "n")
    assert [f.name for f in records.fields(p)] == ["x", "y", "tags", "note"]
    assert records.fields(Point) == records.fields(p)
    d = records.asdict(p)
    assert d == {"x": 1.0, "y": 2.0, "tags": [[1]], "note": "n"}
    assert d["tags"] is not p.tags and d["tags"][0] is not p.tags[0]  # copied deeply
    assert records.astuple(p) == (1.0, 2.0, [[1]], "n")
    q = records.replace(p, y=5.0)
    assert (q.x, q.y, q.note) == (1.0, 5.0, "n") and p.y == 2.0
    with pytest.raises(TypeError):
        records.fields(object())


@record(frozen=True)
class _Stored:
    a: int
    b: tuple = ()


def test_frozen_records_hash_their_compared_fields():
    assert hash(_Stored(1, (2,))) == hash(_Stored(1, (2,))) == hash((1, (2,)))


def test_copies_and_pickles():
    s = _Stored(1, (2,))
    assert copy.copy(s) == s and copy.deepcopy(s) == s
    assert pickle.loads(pickle.dumps(s)) == s


def test_a_record_extending_a_record_is_refused():
    with pytest.raises(TypeError, match="cannot extend"):
        @record
        class _More(_Stored):
            c: int = 0
