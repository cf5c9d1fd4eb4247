"""In-process lock-step simulation: vehicle + thesis sampling + outer loop (no network)."""
