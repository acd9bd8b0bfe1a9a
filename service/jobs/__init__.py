"""Jobs: the queue's rows, their results and time histories, and the /v1/jobs routes."""
