"""One module per mathematical claim of the paper (installed as lyap_rl.proofs)."""
