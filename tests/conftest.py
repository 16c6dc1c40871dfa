import pytest

from hexgait.config import default_config
from hexgait.gait.memory import GaitMemory


@pytest.fixture(scope="session")
def config():
    return default_config()


@pytest.fixture(scope="session")
def memory(config):
    return GaitMemory.from_config(config)
