"""Live and recorded visualisation (rerun)."""
