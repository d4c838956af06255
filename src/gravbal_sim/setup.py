from setuptools import find_packages, setup

package_name = 'gravbal_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/data', ['data/trajectories.yaml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='gravbal dev',
    maintainer_email='gravbal@example.org',
    description='Simulated robots for gravbal: joint-state sources for the analyser.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'sim = gravbal_sim.sim_node:main',
        ],
    },
)
