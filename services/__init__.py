"""The processes of Sapling: one module per service, the bus layer they share, the recorder and the supervisor."""

__all__: list[str] = []
