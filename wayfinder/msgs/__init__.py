"""Generated protobuf classes; the sources are in proto/wayfinder/msgs (run `wayfinder gen-proto`)."""
