"""hexcot.data: the shipped artefacts (the COT table, sample terrains, an example robot), read through
``importlib.resources`` (see :func:`hexcot.costmodel.util.data_file`); data/README.md says where each comes from."""
