"""The jobs behind the ``hpsl`` command, now experiments in :mod:`hpsl.experiments`.

This module re-exports them so that old imports keep working:

- :func:`apartment_job` (the default job): :mod:`hpsl.experiments.apartment`;
- :func:`corridor_recognition_job` (``hpsl recognize``): :mod:`hpsl.experiments.recognition`;
- :func:`sine_job` (``hpsl sine``): :mod:`hpsl.experiments.sine`.
"""

from hpsl.experiments.apartment import apartment_job
from hpsl.experiments.recognition import corridor_recognition_job
from hpsl.experiments.sine import sine_job

__all__ = ["apartment_job", "corridor_recognition_job", "sine_job"]
