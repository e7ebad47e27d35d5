"""Transitional alias: the re-plan segment law now lives in :mod:`tetherdeploy.core.deployment_law`.

``_segment`` is :func:`tetherdeploy.core.deployment_law.segment_law` (same signature and
output rows) and ``segment_programs`` its Python wrapper. Import them from
``deployment_law``; this module goes once nothing imports it.
"""

from tetherdeploy.core.deployment_law import segment_law as _segment
from tetherdeploy.core.deployment_law import segment_programs

__all__ = ["_segment", "segment_programs"]
