"""Past one machine: frames, tiles and regression suites on a Dask ``distributed`` cluster.

``bundle`` packs a scene and the files it names for workers that share no
folder with the client; ``frames`` renders jobs (frames, tiles) in this
process, in forked processes or on a cluster, and hands back their pixels;
``tiles`` cuts a frame into tiles and pastes them together; ``suite``
compares two folders of images pair by pair; ``connect`` reaches a cluster.
"""
