"""Small helpers shared by every subpackage (atomic file output, progress bars, seeding)."""
