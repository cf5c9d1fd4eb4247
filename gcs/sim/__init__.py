"""In-process lock-step simulation: vehicle + thesis sampling structure + outer loop (no network)."""
