# UNTESTED here (no conda on the project's machines); mirrors envs/ringcap.txt for clusters that deploy with
# `snakemake --software-deployment-method conda`. The pip sets in envs/*.txt are the reference. The BlazePose files
# for real footage (config/models/blazepose.yaml) are not part of it: run envs/install_models.py with the env's python.
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python=3.11
  - pip
  - ffmpeg
  - pip:
      - -r ../ringcap.txt
      - -e ../..
