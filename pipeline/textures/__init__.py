"""Texture objects and the texture units that sample them: formats, mipmaps, level of detail, wrapping, cube maps."""
