"""babt service: HTTP API, job queue in the database, and worker processes around ``solver``."""
