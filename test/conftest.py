"""Fixtures shared by the test modules that talk to kinematics_node over DDS."""

import pytest


@pytest.fixture(scope='module')
def probe(request):
    """Yield a Probe in the test module's own domain (its ``DOMAIN_ID``); close it after."""
    from ros_helpers import probe_in

    with probe_in(request.module.DOMAIN_ID) as p:
        yield p
