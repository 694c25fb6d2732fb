"""Data sets from models: camera sets, poses other tools load, masks and boxes (docs/guide/datasets.md).

A data set is a batch spec with a [dataset] table (fsgl/dataset/spec.py): `fsgl batch
dataset.toml --out-dir DIR` renders its frames as jobs and then writes transforms.json,
cameras.json, coco.json and bop/ (fsgl/dataset/write.py).
"""
