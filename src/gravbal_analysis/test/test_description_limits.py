"""The checks of robot descriptions (models/description_limits.py) on small hand-built URDFs:
every limit just under passes and just over is refused naming the limit; every defect is
refused naming it; the real URDFs of example-robot-data pass; Pinocchio's recursive parser
survives the deepest chain the limits allow only because it runs on the big stack."""
import subprocess
import sys
import textwrap

import pytest

from gravbal_analysis.core.errors import RequestError
from gravbal_analysis.models.description_limits import (LIMITS, PARSE_STACK_BYTES,
                                                        DescriptionRefused, UrdfError,
                                                        check_urdf, run_with_stack)
from gravbal_analysis.robots.loader import robot_from_urdf

from example_robots import robots_dir

INERTIAL = ('<inertial><mass value="{m}"/><origin xyz="0 0 0.05"/><inertia ixx="{ixx}" '
            'ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial>')


def link(name, m='1', ixx='0.01', iyy='0.01', izz='0.01', extra=''):
    return (f'<link name="{name}">' + INERTIAL.format(m=m, ixx=ixx, iyy=iyy, izz=izz) + extra
            + '</link>')


def joint(name, parent, child, kind='revolute', origin='0 0 0.1'):
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"'
            f'/><origin xyz="{origin}"/><axis xyz="0 1 0"/><limit effort="10" lower="-3" '
            'upper="3" velocity="1"/></joint>')


def robot(*parts, name='r', head=''):
    return head + f'<robot name="{name}">' + ''.join(parts) + '</robot>'


def chain(n):
    """A chain of n revolute joints (n + 1 links)."""
    return robot('<link name="l0"/>', *(link(f'l{i}') + joint(f'j{i}', f'l{i-1}', f'l{i}')
                                        for i in range(1, n + 1)))


def star(n_links):
    """A root with n_links - 1 children (chain depth 1)."""
    return robot('<link name="l0"/>', *(link(f'l{i}') + joint(f'j{i}', 'l0', f'l{i}')
                                        for i in range(1, n_links)))


GOOD = chain(2)


def refused(text, match):
    with pytest.raises(DescriptionRefused, match=match) as info:
        check_urdf(text, 'test')
    assert 'robot description refused' in str(info.value)
    return str(info.value)


# -- each limit: just under passes, just over is refused naming it ------------------------------

def padded(n_bytes):
    """GOOD padded with an XML comment to exactly n_bytes bytes of UTF-8."""
    base = GOOD.encode()
    pad = n_bytes - len(base) - len('<!---->')
    return base.replace(b'<robot name="r">', b'<robot name="r"><!--' + b'x' * pad + b'-->')


def test_max_bytes():
    assert len(padded(LIMITS.max_bytes)) == LIMITS.max_bytes
    assert check_urdf(padded(LIMITS.max_bytes), 'test').chain_depth == 2
    msg = refused(padded(LIMITS.max_bytes + 1), r'\(max_bytes\)')
    assert f'{LIMITS.max_bytes + 1:,} bytes > the limit of {LIMITS.max_bytes:,}' in msg
    # a str: characters first (no encoding of a huge str), then its UTF-8 bytes
    refused('x' * (LIMITS.max_bytes + 1), r'characters > the limit .* \(max_bytes\)')
    two_byte = padded(LIMITS.max_bytes - 1).decode().replace('x', '\u00e9', 1)   # + 1 byte
    assert len(two_byte) < LIMITS.max_bytes < len(two_byte.encode()) + 1
    assert check_urdf(two_byte, 'test')
    refused(padded(LIMITS.max_bytes).decode().replace('x', '\u00e9', 1),
            r'4,194,305 bytes > .*\(max_bytes\)')


def with_fillers(n_elements):
    """GOOD (8 elements of its own... counted below) plus flat <gazebo/> elements."""
    own = GOOD.count('<') - GOOD.count('</')
    return GOOD.replace('</robot>', '<gazebo/>' * (n_elements - own) + '</robot>')


def test_max_elements():
    check_urdf(with_fillers(LIMITS.max_elements), 'test')
    refused(with_fillers(LIMITS.max_elements + 1),
            r'100,001 XML elements \(or more\) > the limit of 100,000 \(max_elements\)')


def nested(depth):
    """GOOD with a <gazebo> nest reaching XML depth ``depth`` (<robot> is 1)."""
    n = depth - 1
    return GOOD.replace('</robot>', '<gazebo>' * n + '</gazebo>' * n + '</robot>')


def test_max_depth():
    check_urdf(nested(LIMITS.max_depth), 'test')
    refused(nested(LIMITS.max_depth + 1),
            r'65 levels of XML nesting \(or more\) > the limit of 64 \(max_depth\)')
    refused(nested(100_000), r'\(max_depth\)')          # 10^5 nested: stops at 65


def test_max_links():
    assert check_urdf(star(LIMITS.max_links), 'test').chain_depth == 1
    refused(star(LIMITS.max_links + 1), r'1,001 links > the limit of 1,000 \(max_links\)')
    refused(chain(5000), r'5,001 links > the limit of 1,000 \(max_links\)')


def test_max_joints():
    check_urdf(star(LIMITS.max_joints), 'test')             # 999 joints
    extra = ''.join(joint(f'x{i}', 'l1', 'l2', 'fixed') for i in range(2))
    at = star(LIMITS.max_joints).replace('</robot>', extra[:len(extra) // 2] + '</robot>')
    with pytest.raises(DescriptionRefused) as info:       # 1,000 joints: a later check refuses
        check_urdf(at, 'test')
    assert 'max_joints' not in str(info.value) and 'two parents' in str(info.value)
    over = star(LIMITS.max_joints).replace('</robot>', extra + '</robot>')
    refused(over, r'1,001 joints > the limit of 1,000 \(max_joints\)')


def test_max_chain_depth():
    assert check_urdf(chain(LIMITS.max_chain_depth), 'test').chain_depth == 256
    refused(chain(LIMITS.max_chain_depth + 1),
            r'257 joints of chain depth \(or more\) > the limit of 256 \(max_chain_depth\)')
    refused(chain(999), r'257 joints of chain depth .*\(max_chain_depth\)')   # 1,000 links


def test_max_name_length():
    ok = 'n' * LIMITS.max_name_length
    check_urdf(GOOD.replace('"l2"', f'"{ok}"'), 'test')
    refused(GOOD.replace('"l2"', f'"{ok}x"'),
            r'link name of 257 characters > the limit of 256 \(max_name_length\)')
    refused(GOOD.replace('name="j1"', f'name="{ok}x"'), r'joint name .*\(max_name_length\)')
    refused(GOOD.replace('name="r"', f'name="{ok}x"'), r'the robot name .*\(max_name_length\)')


# -- defects --------------------------------------------------------------------------------

BILLION_LAUGHS = ('<?xml version="1.0"?><!DOCTYPE lolz [<!ENTITY lol0 "lol">'
                  + ''.join(f'<!ENTITY lol{i} "{("&lol" + str(i - 1) + ";") * 10}">'
                            for i in range(1, 10))
                  + ']><robot name="&lol9;"><link name="a"/></robot>')


@pytest.mark.parametrize('text, match', [
    (BILLION_LAUGHS, r'a DTD \(<!DOCTYPE \.\.\.>\): DTDs and entity declarations are refused'),
    (robot('<link name="a"/>', head='<!DOCTYPE robot>'), 'a DTD'),
    (robot('<link name="a"/>', head='<!DOCTYPE robot SYSTEM "file:///etc/passwd">'), 'a DTD'),
    (GOOD.encode().replace(b'name="l1"', b'name="l\xff1"'),
     r'not UTF-8: byte \d+ is 0xff \(invalid start byte\)'),
    ('<robot name="r"><link name="a\udcff"/></robot>', r'not UTF-8: character 29'),
    (GOOD.replace('<mass value="1"/>', '<mass value="nan"/>', 1),
     r'link l1: <mass value="nan">: expected 1 finite decimal number'),
    (GOOD.replace('<mass value="1"/>', '<mass value="NaN"/>', 1), 'finite decimal number'),
    (GOOD.replace('<mass value="1"/>', '<mass value="1e999"/>', 1), 'finite decimal number'),
    (GOOD.replace('<mass value="1"/>', '<mass value="-1"/>', 1), 'link l1: negative mass -1'),
    (GOOD.replace('origin xyz="0 0 0.1"', 'origin xyz="0 inf 0.1"', 1),
     r'joint j1: <origin xyz="0 inf 0.1">: expected 3 finite decimal numbers'),
    (GOOD.replace('axis xyz="0 1 0"', 'axis xyz="0 1"', 1), 'expected 3 finite decimal'),
    (GOOD.replace('effort="10"', 'effort="1_0"', 1), r'<limit effort="1_0">'),
    (GOOD.replace('ixx="0.01"', 'ixx="-0.5"', 1),
     r'link l1: the inertia is not positive semi-definite \(principal moments -0.5'),
    (GOOD.replace('ixy="0"', 'ixy="0.02"', 1), 'not positive semi-definite'),
    (GOOD.replace('</robot>', joint('j3', 'l0', 'l2') + '</robot>'),
     'closed chain: link l2 is the child of joints j2 and j3 (two parents)'),
    (GOOD.replace('<parent link="l1"/>', '<parent link="l2"/>'),
     'closed chain: links l2 form a loop (joint cycle)'),
    (robot(link('base'), link('a'), link('b'), joint('j0', 'base', 'a'), joint('j1', 'a', 'b'),
           link('c'), link('d'), joint('j2', 'c', 'd'), joint('j3', 'd', 'c')),
     r'closed chain: links c, d form a loop \(joint cycle\)'),
    (robot(link('a'), link('b'), joint('j1', 'a', 'b'), joint('j2', 'b', 'a')),
     r'closed chain: no root link \(the joints form a loop\)'),
    (GOOD.replace('<parent link="l0"/>', ''), r'joint j1 needs <parent link=\.\.\.>'),
    (GOOD.replace('<parent link="l0"/>', '<parent/>'), 'joint j1 needs <parent'),
    (GOOD.replace('<child link="l2"/>', '<child link="l9"/>'),
     "joint j2 refers to a link 'l9' that the URDF does not define"),
    (GOOD.replace('</robot>', link('l1') + '</robot>'), "duplicate link name 'l1'"),
    (GOOD.replace('name="j2"', 'name="j1"'), "duplicate joint name 'j1'"),
    (GOOD.replace('name="l2"', 'name=""'), 'a link (number 3) has no name'),
    (GOOD.replace('<link name="l0"/>', '<link/>'), 'a link (number 1) has no name'),
    (GOOD.replace('name="j1"', 'name="j 1"'), r"joint name 'j 1' has the character ' '"),
    (GOOD.replace('name="l1"', 'name="l&#10;1"').replace('"l1"', '"l&#10;1"'),
     r"has the character '\\n'"),
    (GOOD.replace('name="r"', 'name="r\u200b"'), r"the robot name 'r\u200b'"),
    (robot(link('a'), link('b')), 'links a, b are not connected (several roots)'),
])
def test_defects_are_refused_naming_them(text, match):
    """``match``: a regular expression or, literally, a part of the message."""
    import re
    msg = refused(text, None)
    assert re.search(match, msg) or match in msg, msg


def test_entity_bomb_is_refused_before_any_expansion():
    """The DTD is refused at '<!DOCTYPE' (expat reports it before reading the entities), so
    no entity is declared or expanded; without the check expat 2.5's amplification limit is
    what stops it (a plain XML error)."""
    import xml.etree.ElementTree as ET
    with pytest.raises(ET.ParseError, match='amplification'):
        ET.fromstring(BILLION_LAUGHS)
    refused(BILLION_LAUGHS, 'a DTD')


def test_not_xml_and_not_a_robot_stay_urdf_errors():
    with pytest.raises(UrdfError, match=r'not a URDF \(XML error: .*line 1'):
        check_urdf('<robot name="x"><link name="a">', 'test')
    with pytest.raises(UrdfError, match=r'the root element is <sdf>'):
        check_urdf('<sdf/>', 'test')


def test_robot_from_urdf_refuses_with_a_request_error():
    with pytest.raises(RequestError, match=r'5,001 links > the limit of 1,000 \(max_links\)'):
        robot_from_urdf(chain(5000).encode(), source='/robot_description')
    with pytest.raises(RequestError, match=r'not UTF-8: byte 0 is 0xff'):
        robot_from_urdf(b'\xff<robot/>', source='/robot_description')
    with pytest.raises(RequestError, match=r'not a URDF \(XML expected'):
        robot_from_urdf('puma560', source='/robot_description')
    assert robot_from_urdf(GOOD.encode(), source='/robot_description').nq == 2


def test_a_triangle_inequality_violation_is_reported_not_refused():
    """Cheng's PUMA 560 link 3 (0.066 + 0.0125 < 0.086 kg m^2) breaks the triangle
    inequality; it is reported, the robot is built."""
    text = GOOD.replace('ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"',
                        'ixx="0.066" ixy="0" ixz="0" iyy="0.0125" iyz="0" izz="0.086"', 1)
    c = check_urdf(text, 'test')
    assert len(c.warnings) == 1 and 'link l1' in c.warnings[0]
    assert 'triangle inequality' in c.warnings[0]
    assert check_urdf(GOOD, 'test').warnings == ()
    assert robot_from_urdf(text, source='test').desc.warnings == c.warnings


def test_the_urdfs_of_example_robot_data_pass():
    """Every URDF of example-robot-data passes, but romeo_laas_small (link body's inertia has a
    principal moment of -0.021 kg m^2) and ur3.urdf (no <link>: a stub)."""
    refused_files = {}
    files = sorted(robots_dir().rglob('*.urdf'))
    assert len(files) > 60
    for f in files:
        try:
            check_urdf(f.read_bytes(), str(f))
        except UrdfError as exc:
            refused_files[f.name] = str(exc)
    assert sorted(refused_files) == ['romeo_laas_small.urdf', 'ur3.urdf'], refused_files
    assert 'link body: the inertia is not positive semi-definite' in refused_files[
        'romeo_laas_small.urdf']


# -- Pinocchio's recursive parser and the stack -------------------------------------------------

PARSE = textwrap.dedent('''
    import sys, threading
    sys.path.insert(0, {test_dir!r})
    import pinocchio as pin
    from test_description_limits import chain
    text = chain({n})
    if {stack}:
        threading.stack_size({stack})
        t = threading.Thread(target=lambda: print(pin.buildModelFromXML(text).njoints))
        t.start(); t.join()
    else:
        from gravbal_analysis.models.description_limits import run_with_stack
        print(run_with_stack(pin.buildModelFromXML, text).njoints)
''')


def _parse_in_child(n, stack):
    from pathlib import Path
    code = PARSE.format(test_dir=str(Path(__file__).parent), n=n, stack=stack)
    return subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)


def test_a_deep_chain_kills_a_small_stack_and_parses_on_the_big_one():
    """A 2,000-level chain (8x the limit) kills a process whose parsing thread has a 1 MiB stack
    (SIGSEGV: Pinocchio recurses once per level, ~2.2 KiB each, measured crash at ~460
    levels) and parses on run_with_stack's; the deepest chain the limits allow parses too."""
    small = _parse_in_child(2000, 1024 * 1024)
    assert small.returncode == -11, (small.returncode, small.stderr[-500:])
    big = _parse_in_child(2000, 0)
    assert big.returncode == 0 and big.stdout.split() == ['2001'], big.stderr[-500:]
    assert PARSE_STACK_BYTES >= 32 * 2 ** 20


def test_run_with_stack_returns_and_raises_in_the_caller():
    import pinocchio as pin
    assert run_with_stack(pin.buildModelFromXML, chain(LIMITS.max_chain_depth)).njoints == 257
    with pytest.raises(ZeroDivisionError):
        run_with_stack(lambda: 1 / 0)


def test_the_limits_table_is_in_the_readme_and_docs():
    """README and docs/urdf.md show LIMITS as they are (limits_table)."""
    from pathlib import Path
    from gravbal_analysis.models.description_limits import limits_table
    root = Path(__file__).resolve().parents[3]
    table = limits_table()
    assert table in (root / 'docs/urdf.md').read_text()
    assert '\n'.join('  ' + line for line in table.splitlines()) in (
        root / 'README.md').read_text()
