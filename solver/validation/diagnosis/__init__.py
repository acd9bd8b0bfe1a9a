"""The diagnosis (VALIDATION.md 5): which effect explains a model-test difference.

``diagnose.diagnose`` screens the catalog's effects by probe solves (``rounds``), fits the
leaders by bounded least squares on whitened residuals (``fit``, ``likelihood``, ``curves``),
bounds each fitted parameter (standard errors, a likelihood-ratio region, the mesh bias:
``mesh_bias``) and writes the report (``report``). ``state`` holds a resumable diagnosis;
``sequence`` handles shot sequences; ``synthetic`` makes measurements from a model run.
"""
