"""The live Foxglove view: channel names, the SDK adapter and the shipped layout."""
