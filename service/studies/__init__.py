"""Studies: one measurement and a sequence of model revisions, each run and scored."""
