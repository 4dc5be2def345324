import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture(scope="session", autouse=True)
def zenoh_keys(tmp_path_factory):
    """``hypergoal-keys init`` into a folder of this test run, named by ``$HYPERGOAL_KEYS`` for every process the
    tests start: the shipped arm configs' mutual TLS works as after a user's own ``hypergoal-keys init``."""
    from hypergoal.drivers.keys import KEYS_ENV, main

    folder = tmp_path_factory.mktemp("keys")
    assert main(["init", str(folder)]) == 0
    previous = os.environ.get(KEYS_ENV)
    os.environ[KEYS_ENV] = str(folder)
    yield folder
    if previous is None:
        os.environ.pop(KEYS_ENV, None)
    else:
        os.environ[KEYS_ENV] = previous
