"""The Python side of the C contract: the one door to the generated C.

binding (ctypes, refusing C the gate has not stamped), batch, the C loop
(cloop), errors, stamp, staleness, params, workspace, geometry, the
measured-data layout.  Everything above it (sim/, ident/, design/,
studies/) and beside it (verify/, crosscheck/, bench/) reaches the C
through here; nothing here imports those.
"""
