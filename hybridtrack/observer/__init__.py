"""The observer: reliability signals and the hybrid trackers that hand control between trackers."""
