"""Offline contact placement (SPEC section 4, paper eq. 6-9)."""
