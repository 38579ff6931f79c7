"""The one link syntax (link_spec.py) against the daemon's (hw::link_problem, test_hw_settings.cpp)."""

import pytest

from pmilc_tools.link_spec import LinkSpecError, parse_link


def test_the_three_forms_and_the_old_spelling():
    assert parse_link("unix:/tmp/r.sock") == parse_link("pmilc_unix:/tmp/r.sock")
    assert (parse_link("unix:/tmp/r.sock").kind, parse_link("unix:/tmp/r.sock").channel) == ("unix", "/tmp/r.sock")
    assert (parse_link("socketcan:vcan0").kind, parse_link("socketcan:vcan0").channel) == ("socketcan", "vcan0")
    assert parse_link("lcm").kind == "lcm"


@pytest.mark.parametrize("spec", ["", "can0", "unix:", "socketcan:", "lcm:", "lcm:x", "virtual:x", ":x"])
def test_malformed_specs_are_one_line_errors(spec):
    with pytest.raises(LinkSpecError) as e:
        parse_link(spec)
    assert "\n" not in str(e.value) and "unix:<path>" in str(e.value)


def test_other_python_can_interfaces_only_where_allowed():
    s = parse_link("virtual:bus1", allow_python_can=True)
    assert (s.kind, s.interface, s.channel) == ("python-can", "virtual", "bus1")
