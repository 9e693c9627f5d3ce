"""Per-bout exports (USD, AMASS .npz, TRC) and the table-first, hive-partitioned dataset.

Door of the export stage: :func:`export_bout` (settings :class:`ExportSettings`); dataset files:
:func:`partition_table`, :func:`write_partition_table`, :func:`open_dataset_table`. The table contract
(:data:`TABLES`, :func:`validate_table`, :func:`formats_markdown`) lives in :mod:`ringcap.io.tables`.
"""

from ringcap.export.dataset import (dataset_card_markdown, dataset_kinds, dataset_partitions, open_dataset_table,
                                    partition_metadata, partition_path, partition_summary, partition_table,
                                    stage_sources, write_partition_table)
from ringcap.export.motion import (JointTrack, SmplMotion, joint_tracks_from_joints3d, smpl_motions_from_physics,
                                   smpl_motions_from_table)
from ringcap.export.stage import ExportSettings, export_bout
from ringcap.io.tables import TABLES, TableSpec, formats_markdown, validate_table

__all__ = [
    "TABLES", "ExportSettings", "JointTrack", "SmplMotion", "TableSpec", "dataset_card_markdown", "dataset_kinds",
    "dataset_partitions", "export_bout", "formats_markdown", "joint_tracks_from_joints3d", "open_dataset_table",
    "partition_metadata", "partition_path", "partition_summary", "partition_table", "smpl_motions_from_physics",
    "smpl_motions_from_table", "stage_sources", "validate_table", "write_partition_table",
]
