"""rigid.estimate"""

__all__: list[str] = []
