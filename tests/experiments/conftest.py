"""A small trained stack file shared by the trial tests (fake world, three ToTV demonstrations)."""

import pytest


@pytest.fixture(scope="session")
def totv_stack(tmp_path_factory):
    from hpsl.experiments import apartment_stack
    from hpsl.teacher import Teacher, apartment_behaviors
    from hpsl.worlds import FakeWorld
    from hpsl.worlds.builtin import apartment

    teacher = Teacher(FakeWorld(apartment(), seed=0), seed=0)
    demos = teacher.demonstrations(apartment_behaviors()["ToTV"], n=3)
    path = tmp_path_factory.mktemp("stacks") / "totv.npz"
    apartment_stack().train(demos).save(path)
    return path
