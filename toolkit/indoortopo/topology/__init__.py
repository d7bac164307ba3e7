"""Topology: from a floorplan's free space to rooms, doors and their graph.

The stages in the order a job runs them: cleaning the free mask (``clean``),
the contraction pyramid of chessboard heights (``pyramid``), its component tree
(``tree``), rooms, doors and adjacency (``rooms``, with the room methods of
``_methods``, the wide openings of ``_openings``, the door borders of
``_doorways``, the furniture of ``_furniture`` and robots' scans of ``_scans``),
the GIS layers (``vector``), and the jobs that run them on a floorplan
(``jobs``).  The compiled kernels of these stages sit beside them
(``_kernels``, ``_runs``, ``_trace``, ``_bands`` runs bands in threads).

Imports: this package may import the core modules and ``indoortopo.io``; it is
imported by routing and everything above it, never the other way.  Nothing is
imported here, so ``import indoortopo.topology.rooms`` loads only what rooms needs.
"""
