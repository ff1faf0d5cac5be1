import sys
from paraview.simple import OpenDataFile, UpdatePipeline
src = OpenDataFile(sys.argv[1])
times = list(src.TimestepValues) if src.TimestepValues else []
print("reader:", src.GetXMLLabel(), "timesteps:", len(times), "first/last t:", times[:1], times[-1:])
for t in [times[0], times[-1]] if times else [None]:
    UpdatePipeline(time=t, proxy=src)
    info = src.GetDataInformation()
    print(f"t = {t}: {info.GetNumberOfCells()} cells, {info.GetNumberOfPoints()} points, bounds {info.GetBounds()}")
    for a in src.CellData:
        print(f"  cell array {a.GetName():8s} components {a.GetNumberOfComponents()} range {a.GetRange(-1) if a.GetNumberOfComponents()>1 else a.GetRange()}")
