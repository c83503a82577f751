"""The service's tests run a real server on loopback: :class:`rksp.service.launch.ServerProcess`
(one planning worker unless the test's ``env`` says otherwise)."""

from __future__ import annotations

from rksp.service.launch import ServerProcess as Server

__all__ = ["Server"]
