"""Verification machinery (see lyap_rl.verify)."""
