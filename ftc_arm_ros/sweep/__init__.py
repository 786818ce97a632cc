"""``ftc_arm sweep``: parameter campaigns over the offline core (docs/campaigns.md).

A campaign file names a base ROS parameter file, the controllers, a grid and seeded random
samples; every combination runs through a batch engine (``core.batch.simulate_batch`` by
default), in this process or on a dask cluster, and lands in results.csv, summary.json and
figures. The names below are the public API.
"""

from ..core.batch import BatchResult
from .campaign import DEFAULT_MAX_RUNS, Campaign, build_scenario, campaign_from_mapping, load_campaign, run_document
from .errors import BackendError, CampaignError, ResumeError, SweepError, SweepInterrupted
from .results import CAMPAIGN_JSON, RESULTS_CSV, SUMMARY_JSON, detection_columns, metric_columns
from .runner import BATCH_SIZE, Engine, SweepResult, emit_config, load_resolved, run_sweep, scalar_engine

__all__ = [
    "BATCH_SIZE",
    "CAMPAIGN_JSON",
    "DEFAULT_MAX_RUNS",
    "RESULTS_CSV",
    "SUMMARY_JSON",
    "BackendError",
    "BatchResult",
    "Campaign",
    "CampaignError",
    "Engine",
    "ResumeError",
    "SweepError",
    "SweepInterrupted",
    "SweepResult",
    "build_scenario",
    "campaign_from_mapping",
    "detection_columns",
    "emit_config",
    "load_campaign",
    "load_resolved",
    "metric_columns",
    "run_document",
    "run_sweep",
    "scalar_engine",
]
