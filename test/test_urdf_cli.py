"""
The URDF generator run as ROS and a shell run it: urdfdom's check_urdf and the command line.

check_urdf (urdfdom's own C++ parser, Debian's liburdfdom-tools) reads the
generated files as robot_state_publisher does; the command line runs as a
program of its own (its exit status, its one-line errors, nothing written on
an error), and numpy's baseline SIMD kernels in a fresh interpreter give the
same numbers.  The in-process tests are in test_urdf.py.
"""

import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest
from test_urdf import _robot, _same_model, assert_same_text_and_numbers
from wheel_loader_kinematics.descriptions import load_linkage
from wheel_loader_kinematics.loader.hinge import builtin_loader_path
from wheel_loader_kinematics.ros import urdf
import yaml

# --------------------------------------------------------------------------
# check_urdf and the baseline SIMD path


@pytest.mark.parametrize('name', ['li2015', 'loader_5t'])
def test_check_urdf_accepts_the_generated_urdf(name, tmp_path):
    tool = shutil.which('check_urdf')
    if tool is None:
        pytest.skip('check_urdf is not on PATH (Debian package liburdfdom-tools; '
                    'scripts/setup.sh installs it where apt-get is available)')
    path = tmp_path / f'{name}.urdf'
    path.write_text(urdf.urdf_xml(load_linkage(name)), encoding='utf-8')
    done = subprocess.run([tool, str(path)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stdout + done.stderr
    assert 'Successfully Parsed XML' in done.stdout
    assert 'root Link: base_link' in done.stdout


def test_check_urdf_refuses_a_broken_urdf(tmp_path):
    """The check above can fail: a joint whose child link does not exist is refused."""
    tool = shutil.which('check_urdf')
    if tool is None:
        pytest.skip('check_urdf is not on PATH (Debian package liburdfdom-tools)')
    text = urdf.urdf_xml(load_linkage('loader_5t'))
    text = text.replace('<child link="bucket_tip"', '<child link="no_such_link"')
    path = tmp_path / 'broken.urdf'
    path.write_text(text, encoding='utf-8')
    done = subprocess.run([tool, str(path)], capture_output=True, text=True, timeout=60)
    assert done.returncode != 0


@pytest.mark.parametrize('name', ['li2015', 'loader_5t'])
def test_the_generator_agrees_with_itself_on_the_baseline_simd_path(name):
    """
    The xacro from numpy's baseline SIMD kernels is the xacro of its best ones, to NUMBER_RTOL.

    ``NPY_DISABLE_CPU_FEATURES`` turns numpy's dispatched kernels (AVX2 and up) off, as on
    an older CPU: the two texts may differ only in the last bits of their numbers.
    """
    script = ('import sys; from wheel_loader_kinematics import urdf; '
              f'sys.stdout.write(urdf.xacro_macro(*urdf.load_model_inputs({name!r})))')
    texts = []
    for disabled in ('', 'X86_V3 X86_V4 AVX512_ICL AVX512_SPR'):
        env = {**os.environ, 'NPY_DISABLE_CPU_FEATURES': disabled}
        done = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                              env=env, timeout=120, check=True)
        texts.append(done.stdout)
    assert_same_text_and_numbers(texts[0], texts[1], f'{name}: the SIMD paths disagree')
    assert_same_text_and_numbers(texts[0], urdf.xacro_macro(*urdf.load_model_inputs(name)), name)


# --------------------------------------------------------------------------
# Command line


def _cli(*args, cwd=None):
    exe = Path(sys.executable).with_name('wheel-loader-kinematics')
    command = [str(exe)] if exe.exists() else [sys.executable, '-m', 'wheel_loader_kinematics.cli']
    return subprocess.run([*command, 'urdf', *args], capture_output=True, text=True,
                          timeout=120, cwd=cwd)


def test_cli_writes_the_urdf(tmp_path):
    out = tmp_path / 'loader_5t.urdf'
    done = _cli('loader_5t', '-o', str(out))
    assert done.returncode == 0, done.stderr
    robot = _robot(out.read_text(encoding='utf-8'))
    assert robot.robot.name == 'loader_5t'
    _same_model(_robot(urdf.robot_description('loader_5t')), robot)
    to_stdout = _cli(str(builtin_loader_path()))
    assert to_stdout.returncode == 0, to_stdout.stderr
    assert to_stdout.stdout == out.read_text(encoding='utf-8')


def _broken_description(tmp_path):
    data = yaml.safe_load(builtin_loader_path().read_text(encoding='utf-8'))
    del data['hinge_points']['G']
    path = tmp_path / 'broken.yaml'
    path.write_text(yaml.safe_dump(data), encoding='utf-8')
    return path


@pytest.mark.parametrize('bad', ['no_such_loader', 'broken', 'not_yaml', 'nan'])
def test_cli_refuses_a_bad_description_before_writing(bad, tmp_path):
    if bad == 'broken':
        description = str(_broken_description(tmp_path))
    elif bad == 'not_yaml':
        (tmp_path / 'x.yaml').write_text('hinge_points: [unclosed', encoding='utf-8')
        description = str(tmp_path / 'x.yaml')
    elif bad == 'nan':
        text = builtin_loader_path().read_text(encoding='utf-8').replace(
            'O5: [1.972, 0.455]', 'O5: [.nan, 0.455]')
        assert '.nan' in text
        (tmp_path / 'nan.yaml').write_text(text, encoding='utf-8')
        description = str(tmp_path / 'nan.yaml')
    else:
        description = bad
    out = tmp_path / 'out.urdf'
    fresh = _cli(description, '-o', str(out))
    assert fresh.returncode == 2
    assert not out.exists()
    out.write_text('kept', encoding='utf-8')
    again = _cli(description, '-o', str(out))
    assert again.returncode == 2
    assert out.read_text(encoding='utf-8') == 'kept'
    lines = again.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('wheel-loader-kinematics urdf: error: '), \
        again.stderr
    assert 'Traceback' not in again.stderr and again.stdout == ''


def test_cli_unwritable_output_is_one_line(tmp_path):
    done = _cli('li2015', '-o', str(tmp_path / 'missing' / 'x.urdf'))
    assert done.returncode == 1
    assert len(done.stderr.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_cli_bad_option_is_one_line(tmp_path):
    done = _cli('loader_5t', '--no-such-option', '-o', str(tmp_path / 'x.urdf'))
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert '--no-such-option' in done.stderr
    assert list(tmp_path.iterdir()) == []
    assert _cli('--help').returncode == 0
