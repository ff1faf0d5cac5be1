"""Render a column run's last snapshot with ParaView: the column coloured by
the downslope velocity, and u(z), phi(z) and Theta(z) along its axis (Plot Over
Line of the point data). Time values in fields.pvd are iteration numbers.

    granflow run cases/chute/garzo-dufty.toml --out /tmp/gd
    pvpython --force-offscreen-rendering validation/fv/paraview/column.py /tmp/gd/fields.pvd column.png
    # without an offscreen build: xvfb-run -a -s "-screen 0 1280x1024x24" pvpython ...
"""
import sys

from paraview.simple import (CreateLayout, CreateView, GetActiveViewOrCreate, Show, ColorBy,
                             OpenDataFile, PlotOverLine, SaveScreenshot, UpdatePipeline,
                             AssignViewToLayout, GetColorTransferFunction)

pvd, png = sys.argv[1], sys.argv[2]
src = OpenDataFile(pvd)
times = list(src.TimestepValues) if src.TimestepValues else [0.0]
last = times[-1]
UpdatePipeline(time=last, proxy=src)
(x0, x1, y0, y1, z0, z1) = src.GetDataInformation().GetBounds()
print(f"{pvd}: {len(times)} snapshots, iterations {times[0]:g}..{last:g}, depth {z1 - z0:g}")

# Four equal panes side by side: cells 1 | 5 | 13 | 14 of the layout's split tree.
layout = CreateLayout("column")
layout.SplitHorizontal(0, 0.25)
layout.SplitHorizontal(2, 1.0 / 3.0)
layout.SplitHorizontal(6, 0.5)
panes = [1, 5, 13, 14]
column = CreateView("RenderView")
column.OrientationAxesVisibility = 1
column.ViewTime = last
AssignViewToLayout(view=column, layout=layout, hint=panes[0])
shown = Show(src, column)
shown.SetRepresentationType("Surface")
ColorBy(shown, ("POINTS", "velocity", "X"))
shown.SetScalarBarVisibility(column, True)
GetColorTransferFunction("velocity").ApplyPreset("Viridis (matplotlib)", True)
column.CameraPosition = [0.5 * (x0 + x1), -6.0 * (z1 - z0), 0.5 * (z0 + z1)]
column.CameraFocalPoint = [0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * (z0 + z1)]
column.CameraViewUp = [0.0, 0.0, 1.0]
column.ResetCamera()
column.CameraParallelProjection = 1

line = PlotOverLine(Input=src)
line.Point1 = [0.5 * (x0 + x1), 0.5 * (y0 + y1), z0]
line.Point2 = [0.5 * (x0 + x1), 0.5 * (y0 + y1), z1]
line.Resolution = 400
for k, (name, label) in enumerate([("velocity_X", "u [m/s]"), ("phi", "phi"), ("theta", "Theta [m^2/s^2]")]):
    chart = CreateView("XYChartView")
    chart.ViewTime = last
    chart.LeftAxisTitle = "z [m]"
    chart.BottomAxisTitle = label
    AssignViewToLayout(view=chart, layout=layout, hint=panes[k + 1])
    d = Show(line, chart)
    # Plot the field on x against z on y: ParaView draws a profile the way the
    # papers do (height up, quantity across).
    d.UseIndexForXAxis = 0
    d.XArrayName = name
    d.SeriesVisibility = ["arc_length"]
    d.SeriesLabel = ["arc_length", label]
    chart.ChartTitle = f"{label.split()[0]} at iteration {last:g}"
    chart.ShowLegend = 0
layout.SetSize(1440, 900)
SaveScreenshot(png, layout, ImageResolution=[1440, 900])
print("wrote", png)
