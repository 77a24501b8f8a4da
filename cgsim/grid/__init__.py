"""Grid algorithms that more than one stage uses: shortest paths, distance fields, discs.

Below every stage that uses them (predict, planning, run, experiments), so no stage borrows
another's helper. numpy and scipy only; every grid is an (H, W) array on the map frame
([iy, ix], row 0 = south).

- :mod:`cgsim.grid.search`: 8-connected shortest paths (bounded Dijkstra), string pulling;
- :mod:`cgsim.grid.fields`: obstacle and edge distance fields in metres;
- :mod:`cgsim.grid.incremental_edt`: the distance transform redone in a window after cells were
  added;
- :mod:`cgsim.grid.discs`: disc windows.
"""
