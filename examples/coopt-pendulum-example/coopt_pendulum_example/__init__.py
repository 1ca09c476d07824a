"""An example third-party coopt plugin (see docs/plugins.md)."""
