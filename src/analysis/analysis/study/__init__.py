"""Study orchestration: the study sequence, offline and graph backends, driver, experiment."""
