"""Ground-effect detection in forward flight from optical flow (thesis 5.3, 6.3)."""
