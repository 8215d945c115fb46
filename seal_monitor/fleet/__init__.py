"""Fleet analysis: many seals, many bags, on Dask distributed (``seal-monitor fleet``).

Every (bag, seal) is analysed by :func:`seal_monitor.bags.analyze.analyze_bag`, the code
``seal-monitor analyze`` runs, as one Dask task; the results are a fleet table (Parquet and
CSV), a per-seal trend across bags and a Markdown report ranking the seals by risk.

Layer: fleet -> bags -> twin -> physics. Nothing here imports rclpy; ``distributed``,
``pyarrow`` and matplotlib are imported where they are used.
"""

from .engine import DEFAULT_RETRIES, FleetRun, fleet_client, run_fleet
from .errors import FleetError, NoBagsFound, SealsFileError
from .jobs import Job, Outcome, analyse_job, plan_bag
from .seals import Seal, find_bags, load_seals
from .table import FLEET_SCHEMA, TREND_SCHEMA, row_from_doc, trend_rows

__all__ = [
    "DEFAULT_RETRIES", "FLEET_SCHEMA", "TREND_SCHEMA", "FleetError", "FleetRun", "Job",
    "NoBagsFound", "Outcome", "Seal", "SealsFileError", "analyse_job", "find_bags",
    "fleet_client", "load_seals", "plan_bag", "row_from_doc", "run_fleet", "trend_rows",
]
