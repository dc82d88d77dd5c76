"""The built-in validation kinds, one module per case kind (the contract a kind module
fulfils, and how kinds are found, is in ``sphbench.kinds``). A validation never knows which
solver ran.
"""
