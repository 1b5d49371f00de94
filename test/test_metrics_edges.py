"""Edge cases of loader.metrics that the mutation run showed untested, by independent truth."""
