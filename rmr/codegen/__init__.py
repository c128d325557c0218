"""(filled by its stage)"""
