"""Files the package ships: the scenarios (``scenarios/*.yaml``) and the Fast DDS profile for lossy links.

Read through ``social_foraging.resources``, so they are found in a checkout and in an installed wheel alike.
"""
