from setuptools import find_packages, setup

PACKAGE = 'anyteleop_retargeting'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='AnyTeleop developers',
    maintainer_email='anyteleop@example.com',
    description='Optimisation-based retargeting of the human hand onto any robot hand.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'retargeting_node = anyteleop_retargeting.retargeting_node:main',
        ],
    },
)
