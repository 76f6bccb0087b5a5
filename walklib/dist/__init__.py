"""Distribution: a heavy stage's shards run as tasks of a Dask cluster.

    runner      the shard plans of cells (cell ranges), radiosity (circuit
                ranges) and render (frame ranges); each shard is the stage
                program run as a subprocess on a worker, its output sent
                back as bytes; the stage's own --merge joins them (render's
                frames are placed where one run would write them)

Floor 5: may import formats, walklib.cli and every subpackage on floors 1 to 4.
"""
