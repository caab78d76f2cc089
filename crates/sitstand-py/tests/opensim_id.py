"""OpenSim's inverse dynamics of a model and a motion: run by a Python that has the
`opensim` package (pip install opensim). Usage: opensim_id.py MODEL MOTION OUT_DIR;
writes OUT_DIR/id.sto."""

import sys

import opensim as osim

model_path, motion_path, out_dir = sys.argv[1:4]
model = osim.Model(model_path)
model.initSystem()
coords = osim.Storage(motion_path)
tool = osim.InverseDynamicsTool()
tool.setModel(model)
tool.setCoordinatesFileName(motion_path)
tool.setLowpassCutoffFrequency(-1)
tool.setStartTime(coords.getFirstTime())
tool.setEndTime(coords.getLastTime())
tool.setResultsDir(out_dir)
tool.setOutputGenForceFileName("id.sto")
if not tool.run():
    sys.exit("inverse dynamics failed")
