"""Tests of the client SDK (rksp_client)."""
