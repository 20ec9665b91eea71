"""rigid.identify"""

__all__: list[str] = []
