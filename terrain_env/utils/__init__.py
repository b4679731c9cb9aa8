"""Small helpers with no simulator dependency (the classifiers import them without MuJoCo)."""
