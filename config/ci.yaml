# CI: the shipped demo courses plus the real courses of ../shared/data, with the
# studies cut down so the whole run stays within a few minutes.
tracks_dirs: [data/tracks, ../shared/data/courses]
