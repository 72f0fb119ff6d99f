tracker:
  gates: {max_jump_mm: 1e999}
  iterations: "8"
