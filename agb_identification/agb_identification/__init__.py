"""agb_identification: grey-box (prediction error) identification of natural frequencies and damping ratios."""
