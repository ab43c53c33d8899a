"""Running the stages: frames → features (pipeline), scores → decoder → trajectory → metrics
(decoder), multi-stage jobs (workflow)."""
