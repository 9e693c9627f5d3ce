"""Per-bout exports (USD, AMASS .npz, TRC), the table schema registry and the hive-partitioned dataset.

Door of the export stage: :func:`export_bout` (settings :class:`ExportSettings`); dataset partitions:
:func:`write_partition`, :func:`open_dataset_table`; table contract: :func:`validate_table`, :data:`TABLES`.
"""

from ringcap.export.dataset import (dataset_card_markdown, open_dataset_table, partition_dir, partition_metadata,
                                    partition_tables,
                                    partition_summary, read_stage_table, write_partition)
from ringcap.export.motion import (JointTrack, SmplMotion, joint_tracks_from_joints3d, smpl_motions_from_physics,
                                   smpl_motions_from_table)
from ringcap.export.schemas import TABLES, TableSpec, formats_markdown, validate_table
from ringcap.export.stage import ExportSettings, export_bout

__all__ = [
    "TABLES", "ExportSettings", "JointTrack", "SmplMotion", "TableSpec", "dataset_card_markdown", "export_bout",
    "formats_markdown", "joint_tracks_from_joints3d", "open_dataset_table", "partition_dir", "partition_metadata",
    "partition_summary", "partition_tables", "read_stage_table", "smpl_motions_from_physics",
    "smpl_motions_from_table", "validate_table", "write_partition",
]
