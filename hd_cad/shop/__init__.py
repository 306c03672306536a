"""The shop pack: the cutters that make the teeth (hob rack, shaper cutter), the numbers
that inspect them (flank points, pins, tooth thickness) and a drawing per gear."""
