from setuptools import find_packages, setup

package_name = 'kcs_nmpc'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='KCS autopilot maintainers',
    maintainer_email='maintainers@kcs-autopilot.org',
    description='NMPC path follower on the KCS MMG model (CasADi, real-time iteration).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'nmpc = kcs_nmpc.nmpc_node:main',
            'bench = kcs_nmpc.bench:main',
        ],
    },
)
