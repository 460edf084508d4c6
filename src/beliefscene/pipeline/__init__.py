"""Use cases: complete a scene or a spark_dsg graph (``complete``) and serve Hydra over ZMQ (``live``)."""
