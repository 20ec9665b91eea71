"""rigid.model"""

__all__: list[str] = []
