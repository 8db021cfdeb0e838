"""The multibody model's one-call helpers: its MJCF export and the paper's pull procedure."""

from __future__ import annotations

import warnings
from dataclasses import fields
from typing import Any

from ...design.catheter import Catheter
from ._history import PullHistory
from ._model import MultibodyModel
from ._options import MultibodyOptions
from ._spec import MjcfExport, MjcfReloadWarning

__all__ = ["export_mjcf", "mjcf_from_catheter", "simulate_pull"]


def export_mjcf(catheter: Catheter, **options: Any) -> MjcfExport:
    """The multibody model of ``catheter`` as MJCF, with the warnings that go with it.

    Parameters
    ----------
    catheter : Catheter
    **options
        Any :class:`MultibodyOptions` field (``links_per_gap``, ``obstacles`` ...).

    Returns
    -------
    MjcfExport
        Actuator ``pull<i>`` takes the pull of wire i at its puller in metres (0 = straight
        catheter) and can only pull. ``warnings`` is not empty when MuJoCo's XML parser could
        not read the file back (a chain nested deeper than its limit): the message says
        which option to change.
    """
    return MultibodyModel.spec_only(catheter, **options).export()


def mjcf_from_catheter(catheter: Catheter, **options: Any) -> str:
    """MJCF text of the multibody model of ``catheter``, for MuJoCo's own viewer or scripts.

    Parameters
    ----------
    catheter : Catheter
    **options
        Any :class:`MultibodyOptions` field (``links_per_gap``, ``obstacles`` ...).

    Returns
    -------
    str
        A complete ``<mujoco>`` document in SI units; actuator ``pull<i>`` takes the pull of
        wire i at its puller in metres (0 = straight catheter), and can only pull.

    Warns
    -----
    MjcfReloadWarning
        MuJoCo's own XML parser could not load the text back (see :func:`export_mjcf`).

    Examples
    --------
    >>> import mujoco
    >>> from activecath import load_design
    >>> xml = mjcf_from_catheter(load_design("liu2020"), links_per_gap=2)
    >>> mujoco.MjModel.from_xml_string(xml).njnt   # a torsion hinge and a ball per joint
    16
    """
    result = export_mjcf(catheter, **options)
    for note in result.warnings:
        warnings.warn(note, MjcfReloadWarning, stacklevel=2)
    return result.xml


def simulate_pull(catheter: Catheter, wire: int, speed: float, **kwargs: Any) -> PullHistory:
    """The paper's procedure in one call: :meth:`MultibodyModel.pull_history` on a new model.

    Keyword arguments that are :class:`MultibodyOptions` fields configure the model; the rest
    go to :meth:`MultibodyModel.pull_history` (``angles``, ``times``, ``max_pull``, ``others``).
    """
    names = {f.name for f in fields(MultibodyOptions)}
    opts = {k: v for k, v in kwargs.items() if k in names}
    rest = {k: v for k, v in kwargs.items() if k not in names}
    return MultibodyModel(catheter, **opts).pull_history(wire, speed, **rest)
