raise SystemExit(77)  # placeholder
