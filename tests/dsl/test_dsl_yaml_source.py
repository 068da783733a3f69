"""The YAML reader: data, source positions, refused constructs."""

from __future__ import annotations

from rodplan.dsl.yaml_source import load_yaml


def test_positions_of_keys_and_values_are_one_based():
    loaded = load_yaml("a:\n  b: [1, 2.5, x]\n  'c': \"q\"\n", "f.yaml")
    assert loaded.data == {"a": {"b": [1, 2.5, "x"], "c": "q"}}
    assert not loaded.errors
    entry = loaded.source.entry(("a", "b"))
    assert (entry.key.line, entry.key.column) == (2, 3)
    assert (entry.value.line, entry.value.column) == (2, 6)
    assert loaded.source.entry(("a", "b", 2)).value.column == 15
    assert loaded.source.entry(("a", "c")).text_offset == 1
    assert loaded.source.position(("a", "zz", 4)) == loaded.source.entry(("a",)).value


def test_duplicates_and_complex_keys_are_reported_and_skipped():
    loaded = load_yaml("a: 1\nb: 2\na: 3\n[x]: 4\n", "f.yaml")
    assert loaded.data == {"a": 1, "b": 2}
    assert [d.render() for d in loaded.errors] == [
        "f.yaml:3:1: a: duplicate key (first given on line 1)",
        "f.yaml:4:1: a key must be a plain name (found a list)",
    ]


def test_timestamps_stay_text_and_numbers_are_numbers():
    # YAML 1.1 (PyYAML): "1.5e3" has no sign in its exponent, so it is a string; the
    # number validator evaluates it later.  0x10 is not converted (an error, see
    # test_hostile_yaml.py), and yes is text: only true and false are booleans.
    loaded = load_yaml("d: 2024-01-01\ni: 16\nf: 1.5e3\nn: ~\nt: yes\nb: false\n", "f.yaml")
    assert loaded.data == {"d": "2024-01-01", "i": 16, "f": "1.5e3", "n": None, "t": "yes",
                           "b": False}


def test_huge_integers_are_errors_not_crashes():
    loaded = load_yaml("i: " + "9" * 5000 + "\n", "f.yaml")
    assert loaded.data == {"i": None}
    assert loaded.errors[0].message == "not a usable number"
