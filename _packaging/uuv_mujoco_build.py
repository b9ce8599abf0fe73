"""The build backend: setuptools' (``setuptools.build_meta``), less one notice.

An editable install (``pip install -e .``) of a project whose packages are not all under one
source folder (here ``viz/`` installs as ``uuv_mujoco_viz`` and ``models/`` as
``uuv_mujoco.models``) makes setuptools >= 64 emit ``InformationOnly: Editable installation.``,
a warning by class whose text is general advice ("be careful with folders in your working
directory with the same name as your package"); pip shows it as a ``BuildBackendWarning``.
It is the only thing silenced here, and only in ``build_editable``: every other warning of
setuptools, and every other hook, is setuptools' own.
"""

from __future__ import annotations

import warnings

from setuptools import build_meta as _setuptools
from setuptools.build_meta import *  # noqa: F403 - every other hook is setuptools' own


def build_editable(wheel_directory, config_settings=None, metadata_directory=None):
    from setuptools.warnings import InformationOnly

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Editable installation", category=InformationOnly)
        return _setuptools.build_editable(wheel_directory, config_settings, metadata_directory)
