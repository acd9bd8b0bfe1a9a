"""/v1/sweeps: a base spec varied along axes, one child simulation per distinct design."""
