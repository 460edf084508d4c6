"""File formats: scene JSON, Matterport3D, Gibson 3DSG, Spark-DSG (reader and writer), completion files."""
