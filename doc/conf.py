"""
Sphinx configuration of the wheel_loader_kinematics manual (rosdoc2 uses it as is).

rosdoc2 finds this project in the package's standard location (``doc/conf.py``),
wraps it and adds its own theme and the API pages from ``sphinx-apidoc``. The
same project builds on its own with ``python -m sphinx -W -b html doc <out>``
(test/test_doc.py does this with warnings as errors).
"""

import importlib.util
from pathlib import Path
import sys
import xml.etree.ElementTree as ElementTree

TOP = Path(__file__).resolve().parents[1]
# autodoc imports the package from the checkout (no install, no ROS sourcing).
sys.path.insert(0, str(TOP))

_package = ElementTree.parse(TOP / 'package.xml').getroot()
project = _package.findtext('name')
release = version = _package.findtext('version')
author = _package.findtext('maintainer')
copyright = author  # noqa: A001 (Sphinx's configuration name)

extensions = ['myst_parser', 'sphinx.ext.autodoc', 'sphinx.ext.napoleon']
source_suffix = {'.rst': 'restructuredtext', '.md': 'markdown'}
# rosdoc2 writes its generated pages (sphinx-apidoc's, its default index and search) into
# doc/generated and its output into doc/sphinx_output: the manual's own api.md is the API,
# so the generated copies stay out of the build (no object documented twice).
exclude_patterns = ['generated', 'sphinx_output', '_build']
root_doc = 'index'

# GitHub-style anchors for the headings, so the manual's `page.md#section`
# links resolve in Sphinx as they do on GitHub.
myst_heading_anchors = 4

# rosdep has no keys for these PyPI-only dependencies (package.xml says why), so a rosdoc2
# build on a ROS install may lack them; mocked only where they are not installed, so the
# tests' build imports the real modules.
autodoc_mock_imports = [name for name in ('rosbags', 'mcap', 'dask', 'distributed')
                        if importlib.util.find_spec(name) is None]
autodoc_default_options = {'members': True, 'show-inheritance': True}
autodoc_member_order = 'bysource'
autodoc_typehints = 'description'
napoleon_google_docstring = True
napoleon_numpy_docstring = False

html_theme = 'alabaster'
