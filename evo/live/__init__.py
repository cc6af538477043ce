"""The live half (SPEC §7; thesis "Live experiment", "Post-processing"; issue 8): WiiMotes
over hidapi, a hardware double, lossless session logs, frames at a fixed tick, replay and
live estimation, and registration against motion capture. docs/live.md is the user's guide.
"""
