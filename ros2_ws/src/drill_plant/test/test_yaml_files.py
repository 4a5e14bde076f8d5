"""One YAML loader for every file: YAML 1.2 floats, bounded alias expansion, one-line errors."""
import pytest

from drill_plant.yaml_files import MAX_YAML_NODES, read_yaml


class Bad(Exception):
    pass


def _read(tmp_path, text, raw=None):
    f = tmp_path / "f.yaml"
    f.write_bytes(raw if raw is not None else text.encode())
    return read_yaml(f, "test", Bad)[0]


def test_exponent_floats_are_numbers_as_in_yaml_1_2(tmp_path):
    assert _read(tmp_path, "a: 1e6\nb: 79.3e9\nc: -2.5E-3\nd: 1\ne: '1e6'\n") == \
        {"a": 1e6, "b": 79.3e9, "c": -2.5e-3, "d": 1, "e": "1e6"}


def test_a_few_aliases_are_fine_and_an_alias_bomb_is_refused(tmp_path):
    assert _read(tmp_path, "t: &t {x: 1.0}\nu: {e: *t}\n") == {"t": {"x": 1.0},
                                                               "u": {"e": {"x": 1.0}}}
    levels = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    levels += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 10)}]" for i in range(1, 9)]
    with pytest.raises(
        Bad, match=f"expands to .* values through its aliases; at most {MAX_YAML_NODES}"):
        _read(tmp_path, "\n".join(levels) + "\n")


def test_non_utf8_and_broken_files_are_one_line(tmp_path):
    with pytest.raises(Bad, match="is not UTF-8 text"):
        _read(tmp_path, None, raw=b"a: \xff\xfe\n")
    with pytest.raises(Bad, match="broken YAML"):
        _read(tmp_path, "a: [1, 2\n")
