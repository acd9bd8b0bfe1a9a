"""The effect catalog over HTTP (``GET /v1/effects``)."""
