"""Scans larger than one room: partition into room-sized regions, decode each, merge the graphs."""

from graphwrit3r.model.tiling.partition import Partition, PartitionConfig, Region, partition_floor

__all__ = ["Partition", "PartitionConfig", "Region", "partition_floor"]
